#!/usr/bin/env python3
"""Reports module members the framework does not know.

The framework finds a module's optional hooks by name (prepare, begin_cycle, scope, ...), so a
misspelled one is silently ignored. This check reads C++ sources, finds every module (a struct
or class that declares `using contract` or, for aggregators, `accepts`) and reports each public
member function, static member and member type whose name is not one the framework knows for
that kind of module (src/sensorclouds/core/module.hpp lists them). Non-static data members are
the module's parameters and may have any name; constructors too.

Usage: check_modules.py [--skip DIR]... PATH...   (files, or folders searched for .hpp/.h/.cpp)
Exit status 1 when anything is reported, 2 on bad usage.
"""
import pathlib
import re
import sys

ANY = {"name", "bindings", "contract"}
KNOWN = {
    "inserter or processor": ANY | {"operator()", "casts_rays", "scope", "parallel",
                                    "extra_reads", "prepare", "begin_cycle"},
    "aggregator": ANY | {"accepts", "Output", "State", "Shared", "accumulate", "finalize",
                         "share", "persistent", "initial", "prepare"},
}


def blank_comments_and_strings(text):
    """The text with comments, string and character literals blanked (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == 'R' and text.startswith('R"', i):
            m = re.match(r'R"([^(]*)\(', text[i:])
            end = text.find(")" + m.group(1) + '"', i) if m else -1
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append('""' + re.sub(r"[^\n]", " ", text[i + 2:j]))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (min(j, n) - i - 1) + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def matching(text, open_at, open_ch="{", close_ch="}"):
    depth = 0
    for j in range(open_at, len(text)):
        if text[j] == open_ch:
            depth += 1
        elif text[j] == close_ch:
            depth -= 1
            if depth == 0:
                return j
    return len(text) - 1


def statements(body):
    """Depth-1 member declarations of a class body: (offset, text)."""
    out, start, i, paren = [], 0, 0, 0
    while i < len(body):
        c = body[i]
        if c == "(":
            paren += 1
        elif c == ")":
            paren -= 1
        elif c == ";" and paren == 0:
            out.append((start, body[start:i]))
            start = i + 1
        elif c == "{" and paren == 0:
            close = matching(body, i)
            head = body[start:i]
            is_type = re.match(r"\s*(template\s*<.*>\s*)?(struct|class|union|enum)\b", head, re.S)
            is_function = ")" in head and "=" not in head.split("(")[0] and not is_type
            i = close
            if is_function:
                out.append((start, head))
                start = i + 1
        elif c == ":" and paren == 0:
            m = re.search(r"(public|private|protected)\s*$", body[start:i])
            if m and not body.startswith("::", i) and body[i - 1] != ":":
                out.append((start, body[start:i + 1]))
                start = i + 1
        i += 1
    return out


def strip_template(decl):
    decl = decl.strip()
    while decl.startswith("template"):
        lt = decl.find("<")
        depth = 0
        for j in range(lt, len(decl)):
            depth += decl[j] == "<"
            depth -= decl[j] == ">"
            if depth == 0:
                decl = decl[j + 1:].strip()
                break
        else:
            return decl
    return decl


def member_name(decl, cls):
    """(what, name) of one declaration, or None for data members and the like."""
    decl = strip_template(re.sub(r"\[\[.*?\]\]", " ", decl))
    if not decl or decl.startswith(("friend", "static_assert")):
        return None
    m = re.match(r"using\s+(\w+)\s*=", decl)
    if m:
        return ("member type", m.group(1))
    if decl.startswith("using"):
        return None
    m = re.match(r"(struct|class|union|enum(\s+class)?)\s+(\w+)", decl)
    if m:
        return ("member type", m.group(3))
    m = re.search(r"\boperator\b\s*(\(\s*\)|[^\s(]+)", decl)
    if m:
        return ("member function", "operator" + re.sub(r"\s", "", m.group(1)))
    before_eq = decl.split("=")[0]
    if "(" in before_eq:
        m = re.search(r"(~?\w+)\s*\(", before_eq)
        if m and m.group(1).lstrip("~") == cls:
            return None  # a constructor or destructor
        if m and m.group(1) in ("alignas", "decltype", "noexcept", "requires"):
            return None
        return ("member function", m.group(1)) if m else None
    if re.match(r"(static|inline\s+static|static\s+inline)\b", decl):
        m = re.search(r"(\w+)\s*(\[[^\]]*\])?\s*(=|\{|$)", before_eq.strip())
        return ("static member", m.group(1)) if m else None
    return None  # a data member: a parameter


def check(path, text, modules):
    problems = []
    code = blank_comments_and_strings(text)
    for m in re.finditer(r"\b(struct|class)\s+(\w+)\s*(final\s*)?(:[^;{()]*)?\{", code):
        cls = m.group(2)
        open_at = m.end() - 1
        body = code[open_at + 1:matching(code, open_at)]
        decls = statements(body)
        names = {member_name(d, cls) for _, d in decls}
        has = {n for _, n in filter(None, names)}
        if "contract" in has:
            kind = "inserter or processor"
        elif "accepts" in has and "accumulate" in has:
            kind = "aggregator"
        else:
            continue
        modules.append(cls)
        public = m.group(1) == "struct"
        for offset, d in decls:
            access = re.fullmatch(r"\s*(public|private|protected)\s*:", d)
            if access:
                public = access.group(1) == "public"
                continue
            what = member_name(d, cls)
            if not public or what is None or what[1] in KNOWN[kind]:
                continue
            line = code.count("\n", 0, open_at + 1 + offset + len(d) - len(d.lstrip())) + 1
            problems.append(
                f"{path}:{line}: module '{cls}' ({kind}): unknown public {what[0]} '{what[1]}': "
                f"the framework never calls it (it knows {', '.join(sorted(KNOWN[kind]))}); "
                f"a misspelled hook? Make a helper private, or a parameter a data member")
    return problems


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 2
    files, skip, args = [], [], list(argv[1:])
    while len(args) >= 2 and args[0] == "--skip":
        skip.append(pathlib.Path(args[1]).resolve())
        args = args[2:]
    for arg in args:
        p = pathlib.Path(arg)
        if p.is_dir():
            files += sorted(f for f in p.rglob("*") if f.suffix in (".hpp", ".h", ".cpp") and
                            not any(d in f.resolve().parents for d in skip))
        elif p.is_file():
            files.append(p)
        else:
            print(f"{arg}: no such file or folder", file=sys.stderr)
            return 2
    problems, modules = [], []
    for f in files:
        problems += check(f, f.read_text(encoding="utf-8", errors="replace"), modules)
    for p in problems:
        print(p)
    print(f"check_modules: {len(files)} files, {len(modules)} modules, "
          f"{len(problems)} unknown module members")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
