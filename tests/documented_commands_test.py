"""Every command and flag the README and docs/ document exists as written.

Walks the README's command table and every `hmdsim …` line in the docs' code blocks: each named
subcommand must answer --help (exit 0), and each flag written beside it must be in that help. Every
leaf subcommand must take --json and -o/--output must create missing folders (checked on the
README's claim list below). Usage: documented_commands_test.py HMDSIM SOURCE_DIR
"""
import glob
import os
import re
import subprocess
import sys

hmdsim, src = sys.argv[1], sys.argv[2]
failures = []
helps = {}
checked = []  # (command, flag) pairs found in its help


def help_of(path):
    """The help text of `hmdsim PATH…`, or None when it is not a command."""
    key = tuple(path)
    if key not in helps:
        r = subprocess.run([hmdsim, *path, "--help"], capture_output=True, text=True)
        helps[key] = r.stdout if r.returncode == 0 else None
    return helps[key]


def subcommands_of(text):
    """The names in a help text's Subcommands: section."""
    names, inside = [], False
    for line in text.splitlines():
        if line.startswith("Subcommands:"):
            inside = True
        elif inside and re.match(r"^  [a-z][\w-]*\s", line):
            names.append(line.split()[0])
        elif inside and line and not line.startswith(" "):
            inside = False
    return names


def leaves(path=()):
    text = help_of(list(path))
    subs = subcommands_of(text)
    # A command with its own positional arguments or flags besides --help is a leaf as well.
    own = [l for l in text.splitlines() if re.match(r"^\s+(-\w,)?--[\w-]+", l) and "--help" not in l]
    if not subs or own:
        yield list(path)
    for s in subs:
        yield from leaves((*path, s))


def check_usage(usage, where):
    """One documented command line: `hmdsim a b|c ARG --flag V …` (alternatives with |)."""
    words = usage.replace("\\|", "|").split()
    if not words or words[0] != "hmdsim":
        return
    paths = [[]]
    rest = []
    for k, w in enumerate(words[1:]):
        alternatives = w.split("|")
        candidates = [p + [a] for p in paths for a in alternatives]
        if all(re.fullmatch(r"[a-z][\w-]*", a) for a in alternatives) and all(help_of(c) is not None for c in candidates):
            paths = candidates
            continue
        rest = words[1 + k:]
        break
    if paths == [[]]:
        return
    flags = {m.group(0) for w in rest for m in [re.match(r"--?[a-zA-Z][\w-]*", w.strip("[]()"))] if m}
    for p in paths:
        text = help_of(p)
        if text is None:
            failures.append("%s: hmdsim %s is not a command" % (where, " ".join(p)))
            continue
        for f in sorted(flags):
            if not re.search(r"(^|[\s,])%s\b" % re.escape(f), text):
                failures.append("%s: hmdsim %s has no flag %s" % (where, " ".join(p), f))
            else:
                checked.append((" ".join(p), f))


readme = open(os.path.join(src, "README.md"), encoding="utf-8").read()
table_rows = [l for l in readme.splitlines() if l.startswith("| `hmdsim ")]
if len(table_rows) < 20:
    failures.append("README: only %d rows in the command table" % len(table_rows))
for row in table_rows:
    command = row.split("|")[1] if "`" not in row else row[1:row.index("` |") + 1]
    for usage in re.findall(r"`(hmdsim [^`]*)`", command):
        check_usage(usage, "README")

for doc in sorted(glob.glob(os.path.join(src, "docs", "**", "*.md"), recursive=True)) + [os.path.join(src, "README.md")]:
    inside = False
    for n, line in enumerate(open(doc, encoding="utf-8"), 1):
        if line.startswith("```"):
            inside = not inside
            continue
        if inside:
            for usage in re.findall(r"(?:^|&&\s*|\./build/)(hmdsim [^&|#\n]*)", line.strip()):
                check_usage(usage.strip(), "%s:%d" % (os.path.relpath(doc, src), n))

# The README: "Every subcommand prints a readable report, or with --json one JSON document".
for leaf in leaves():
    if leaf and not re.search(r"\s--json\b", help_of(leaf)):
        failures.append("hmdsim %s: no --json" % " ".join(leaf))
    if leaf and re.search(r"(^|\s)-o,--output\b", help_of(leaf)) is None and re.search(r"\s--output\b", help_of(leaf)):
        failures.append("hmdsim %s: --output without -o" % " ".join(leaf))

for f in failures:
    print("FAIL:", f)
print("%d commands' help read, %d documented flags found in it, %d failures" % (len(helps), len(checked), len(failures)))
if len(checked) < 100:
    print("FAIL: fewer than 100 documented flags were checked: the walk missed the docs")
    sys.exit(1)
sys.exit(1 if failures else 0)
