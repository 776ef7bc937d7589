// Starts `sensorclouds ... --view 127.0.0.1:0` for the viewer's tests and finds the port it
// printed. The npm packages come from the build's copy of the viewer package (SC_WEB_MODULES).
import { spawn } from "node:child_process";
import { createRequire } from "node:module";
import path from "node:path";

export function modules() {
  const dir = process.env.SC_WEB_MODULES;
  if (!dir) throw new Error("SC_WEB_MODULES must name the viewer's node_modules (ctest sets it)");
  return createRequire(path.resolve(dir, "..", "package.json"));
}

/// Runs the CLI with `args` (which must hold --view 127.0.0.1:0); resolves once it printed the
/// viewer's address: {port, url, child, lines, logs} (every stdout line so far, and on; the
/// viewer's log lines on stderr).
export function startCli(cli, args, { timeoutMs = 60000 } = {}) {
  return new Promise((resolve, reject) => {
    const child = spawn(cli, args, { stdio: ["ignore", "pipe", "pipe"] });
    const lines = [];
    const logs = [];
    let buffered = "";
    const timer = setTimeout(() => {
      child.kill("SIGKILL");
      reject(new Error(`${cli} printed no viewer address in ${timeoutMs} ms:\n${lines.join("\n")}`));
    }, timeoutMs);
    child.stdout.on("data", (chunk) => {
      buffered += chunk;
      let nl;
      while ((nl = buffered.indexOf("\n")) >= 0) {
        const line = buffered.slice(0, nl);
        buffered = buffered.slice(nl + 1);
        lines.push(line);
        const m = /^viewer: (http:\/\/([\d.]+):(\d+)\/)/.exec(line);
        if (m) {
          clearTimeout(timer);
          resolve({ url: m[1], host: m[2], port: Number(m[3]), child, lines, logs });
        }
      }
    });
    // The status line, and the viewer's log lines ("viewer: client ... left").
    let errBuffered = "";
    child.stderr.on("data", (chunk) => {
      errBuffered += chunk;
      let nl;
      while ((nl = errBuffered.search(/[\r\n]/)) >= 0) {
        const line = errBuffered.slice(0, nl);
        errBuffered = errBuffered.slice(nl + 1);
        if (line.startsWith("viewer:")) logs.push(line);
      }
    });
    child.on("exit", (code) => {
      clearTimeout(timer);
      reject(new Error(`${cli} exited (${code}) before serving the viewer:\n${lines.join("\n")}`));
    });
  });
}

/// Resolves with the exit code once the child ends.
export function exited(child) {
  return new Promise((resolve) => {
    if (child.exitCode !== null) resolve(child.exitCode);
    else child.on("exit", (code) => resolve(code));
  });
}

export function fail(message) {
  console.error(`FAIL: ${message}`);
  process.exit(1);
}
