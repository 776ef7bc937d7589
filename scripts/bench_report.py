#!/usr/bin/env python3
"""Turns the JSON of `sensorclouds bench --json` into a results table, a bar chart and the
README's benchmark section.

    scripts/bench_report.py docs/bench/results.json [--readme README.md] [--chart docs/bench/bench.png]

The chart is rendered by gnuplot (Debian package gnuplot-nox) from the JSON's figures; the README
section is rewritten between the markers <!-- bench:begin --> and <!-- bench:end --> (appended
at the end when the markers are missing). Nothing else in the README is touched.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

BEGIN = "<!-- bench:begin -->"
END = "<!-- bench:end -->"


def us(v):
    """Microseconds as text with a sensible unit."""
    if v is None:
        return "–"
    if v >= 100000:
        return f"{v / 1000:,.0f} ms"
    if v >= 1000:
        return f"{v / 1000:,.2f} ms"
    if v >= 100:
        return f"{v:,.0f} µs"
    return f"{v:,.1f} µs"


def name_of(w):
    if w["workload"] == "cell-cycle":
        t = int(w.get("threads", 1))
        return f"cell-cycle ({t} thread{'' if t == 1 else 's'})"
    cloud = w.get("cloud")
    return f"{w['workload']} ({cloud})" if cloud else w["workload"]


def comparison_rows(doc):
    """(workload, ours median, ours p99, peer label, peer median, ratio, our voxels, peer voxels)."""
    rows = []
    for w in doc["workloads"]:
        if w["workload"] == "scale":
            continue
        ours = w["cycle_us"]
        peers = w.get("peers", {})
        if not peers:
            rows.append((name_of(w), w["points"], ours["median"], ours["p99"], "", None, None,
                         w["voxels"], None))
        for key, p in peers.items():
            # A peer may compare with another of our figures (e.g. hits only, no rays).
            own = p.get("ours_median_us", ours["median"])
            own_p99 = ours["p99"] if own == ours["median"] else None
            rows.append((name_of(w), w["points"], own, own_p99, p["label"], p["median_us"],
                         p.get("ratio_to_ours"), w["voxels"] if own_p99 is not None else None,
                         p["voxels"]))
    return rows


def markdown(doc, chart_rel):
    m = doc["machine"]
    out = []
    out.append("## Measured with `sensorclouds bench`\n")
    out.append(
        f"Measured {doc['date_utc']} on {m['cpu']} ({m['logical_cpus']} logical CPUs, "
        f"{m['mhz']:.0f} MHz, {m['simd']}), {m['os']}, built with {m['compiler']}; our pipelines "
        f"on {doc['threads']} thread(s) unless noted. Every figure is the median of repeated runs "
        "after a warm-up, peers on the same points in the same process. Regenerate with "
        "`scripts/bench.sh` (results in `docs/bench/results.json`).\n")
    out.append(f"![median time per run, ours and peers]({chart_rel})\n")
    out.append("| workload | points | SensorClouds median (p99) | peer | peer median | peer / ours "
               "| voxels ours / peer |")
    out.append("|---|---:|---:|---|---:|---:|---:|")
    for (name, points, med, p99, label, pmed, ratio, vox, pvox) in comparison_rows(doc):
        out.append(
            f"| {name} | {points:,} | {us(med)}{'' if p99 is None else f' ({us(p99)})'}"
            f"{' (hits only)' if p99 is None else ''} | {label or '–'} | {us(pmed)} | "
            f"{'–' if ratio is None else f'{ratio:.1f}×'} | "
            f"{'–' if vox is None else f'{vox:,}'}{'' if pvox is None else f' / {pvox:,}'} |")
    out.append("")
    phases = []
    for w in doc["workloads"]:
        if w["workload"] in ("insert-small", "insert-full", "insert-cloud", "occupancy"):
            ph = w["phases"]
            phases.append(
                f"| {name_of(w)} | {us(ph['insert']['median_us'])} | "
                f"{us(ph['aggregate']['median_us'])} | {us(ph['reset']['median_us'])} | "
                f"{us(w['cycle_us']['median'])} | {w['model_bytes'] / 1048576:.1f} MiB |")
    if phases:
        out.append("| workload | insert | aggregate / finalize | frame reset | cycle | model |")
        out.append("|---|---:|---:|---:|---:|---:|")
        out.extend(phases)
        out.append("")
    for w in doc["workloads"]:
        if w["workload"] == "occupancy" and "agreement_pct" in w:
            out.append(
                f"Occupancy ({w.get('cloud')}): {w['occupied_voxels']:,} occupied and "
                f"{w['free_voxels']:,} free voxels (OctoMap {w['octomap_occupied_voxels']:,} / "
                f"{w['octomap_free_voxels']:,}); the two agree on {w['agreement_pct']:.3f} % of "
                f"the {w['agreement_voxels_both']:,} voxels both classify. Hits only (no rays): "
                f"{us(w['hits_only_cycle_median_us'])} per cycle."
                + (f" The same rays on 2 threads: {us(w['two_threads_cycle_median_us'])} per "
                   f"cycle, {w['peers']['octomap_insert_point_cloud']['median_us'] / w['two_threads_cycle_median_us']:.1f}× "
                   "faster than OctoMap's insertPointCloud."
                   if "two_threads_cycle_median_us" in w
                   and "octomap_insert_point_cloud" in w.get("peers", {}) else "")
                + (f" Rays that end after {w['early_stop_after_cleared']:.0f} voxels in a row "
                   f"already cleared by this frame's earlier rays (`stop_after_cleared`): "
                   f"{us(w['early_stop_cycle_median_us'])} per cycle, "
                   f"{w['peers']['octomap_insert_point_cloud']['median_us'] / w['early_stop_cycle_median_us']:.1f}× "
                   f"faster than OctoMap's insertPointCloud; they leave "
                   f"{w['early_stop_unknown_voxels']:,.0f} of the exact rays' voxels unknown "
                   f"({100.0 * w['early_stop_unknown_voxels'] / (w['occupied_voxels'] + w['free_voxels']):.3f} %) "
                   f"and agree with OctoMap on {w['early_stop_agreement_pct']:.3f} % of the "
                   f"{w['early_stop_agreement_voxels_both']:,.0f} voxels both classify."
                   if "early_stop_cycle_median_us" in w and "early_stop_agreement_pct" in w
                   and "octomap_insert_point_cloud" in w.get("peers", {}) else "") + "\n")
    cells = [w for w in doc["workloads"] if w["workload"] == "cell-cycle"]
    if cells:
        out.append("The simulated cell, full cycles (every device's newest frame to the "
                   "processors' results), stepped at 30 Hz with each frame rendered before its "
                   "cycle; median / p99 of each stage, and the cycle's max:\n")
        out.append("| threads | insert | aggregate | process | cycle | thermal cycles | "
                   "active voxels |")
        out.append("|---:|---:|---:|---:|---:|---:|---:|")
        for w in cells:
            ph = w["phases"]
            cells_txt = " | ".join(
                f"{us(ph[k]['median_us'])} / {us(ph[k]['p99_us'])}"
                for k in ("insert", "aggregate", "process"))
            c = w["cycle_us"]
            out.append(f"| {int(w.get('threads', 1))} | {cells_txt} | {us(c['median'])} / "
                       f"{us(c['p99'])} / {us(c['max'])} | {int(w.get('thermal_cycles', 0))} | "
                       f"{w['voxels']:,} |")
        out.append("")
    scale = [w for w in doc["workloads"] if w["workload"] == "scale"]
    if scale:
        out.append("Scale (mean of x, y, z; cost per point = cycle median / points; memory = "
                   "model bytes reserved / occupied voxels, the pool sized by a counting pass):\n")
        out.append("| points | grid | threads | cycle median | ns / point | voxels | bytes / voxel |")
        out.append("|---:|---|---:|---:|---:|---:|---:|")
        for w in scale:
            res = w["resolution_m"]
            res_text = f"{res * 100:g} cm" if res >= 0.01 else f"{res * 1000:g} mm"
            out.append(
                f"| {w['points']:,} | {w['n']:.0f}³ at {res_text} | {w['threads']:.0f} | "
                f"{us(w['cycle_us']['median'])} | {w['ns_per_point']:.1f} | {w['voxels']:,} | "
                f"{w['bytes_per_voxel']:.0f} |")
        out.append("")
    if doc.get("targets"):
        out.append("| target | measured | goal | |")
        out.append("|---|---:|---:|---|")
        for t in doc["targets"]:
            unit = "×" if t["unit"] == "x" else f" {t['unit']}"
            out.append(f"| {t['what']} | {t['value']:.3g}{unit} | {t['relation']} "
                       f"{t['limit']:g}{unit} | {'met' if t['met'] else '**missed**'} |")
        out.append("")
    return "\n".join(out)


def render_chart(doc, path):
    """A bar chart of median times (log scale): ours next to each peer, per workload."""
    gnuplot = shutil.which("gnuplot")
    if gnuplot is None:
        sys.exit("bench_report: gnuplot not found (Debian: apt-get install gnuplot-nox)")
    bars = []  # (label, ours ms, peer ms)
    for (name, _p, med, _p99, label, pmed, _r, _v, _pv) in comparison_rows(doc):
        if pmed is None:
            continue
        short = (label.replace("OctoMap ", "OctoMap\\n").replace("PCL ", "PCL\\n")
                 .replace(" (rays)", "").replace(" per point (no rays)", "")
                 .replace("plain dense 256^3 float array scan", "dense 256^3\\narray scan"))
        bars.append((f"{name}\\nvs {short}", med / 1000.0, pmed / 1000.0))
    if not bars:
        return
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "bars.dat")
        with open(data, "w") as f:
            for label, ours, peer in bars:
                f.write(f"\"{label}\" {ours:.6g} {peer:.6g}\n")
        script = os.path.join(tmp, "chart.gp")
        with open(script, "w") as f:
            f.write(f"""
set terminal pngcairo size {max(900, 140 * len(bars))},560 font "sans,9"
set output "{path}"
set title "Median time per run (log scale), same points, same process: {doc['machine']['cpu']}, {doc['machine']['logical_cpus']} CPUs"
set style data histogram
set style histogram cluster gap 1
set style fill solid 0.85 border -1
set boxwidth 0.9
set logscale y
set ylabel "milliseconds"
set grid ytics
set key top left
set xtics rotate by 0 font "sans,7"
set bmargin 6
plot "{data}" using 2:xtic(1) title "SensorClouds" lc rgb "#2b7bba", \\
     "" using 3 title "peer" lc rgb "#e08a2c"
""")
        subprocess.run([gnuplot, script], check=True)


def write_readme(readme, section):
    text = open(readme).read() if os.path.exists(readme) else ""
    block = f"{BEGIN}\n{section}\n{END}"
    if BEGIN in text and END in text:
        head = text[:text.index(BEGIN)]
        tail = text[text.index(END) + len(END):]
        text = head + block + tail
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    with open(readme, "w") as f:
        f.write(text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="JSON written by sensorclouds bench --json")
    ap.add_argument("--readme", default=None, help="README to update between the bench markers")
    ap.add_argument("--chart", default=None, help="PNG to render (default: next to the JSON)")
    ap.add_argument("--table", default=None, help="also write the Markdown section to this file")
    a = ap.parse_args()
    with open(a.results) as f:
        doc = json.load(f)
    chart = a.chart or os.path.join(os.path.dirname(os.path.abspath(a.results)), "bench.png")
    render_chart(doc, chart)
    base = os.path.dirname(os.path.abspath(a.readme)) if a.readme else os.getcwd()
    section = markdown(doc, os.path.relpath(chart, base))
    if a.table:
        with open(a.table, "w") as f:
            f.write(section + "\n")
    if a.readme:
        write_readme(a.readme, section)
    if not a.readme and not a.table:
        print(section)


if __name__ == "__main__":
    main()
