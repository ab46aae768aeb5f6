#!/usr/bin/env python3
"""Runs the README's checked examples and fails when what they print differs from what it shows.

A checked example is a ```sh block right after the line `<!-- checked by docs/examples.py -->`.
In it, each line that does not start with `# ` is a command (a line ending in `\\` goes on to
the next), and the `# ` lines after a command are exactly what it prints on stdout (`2>&1` shows an error);
a command followed by none prints nothing. The commands run in order, in one bash, with
`origami-crawl` the binary given, against a server of the script's own on a free port of
127.0.0.1 (the README's `localhost:8080` is that server), in a scratch directory that holds
`examples/` and a fresh database. Nothing is left behind.

    python3 docs/examples.py [--binary target/release/origami-crawl] [--update] [FILE.md ...]

With no file, README.md. `--update` writes what the commands print into the files instead of
failing (review the diff: it is the documentation).
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import queue
import tempfile
import threading
import time

MARK = "<!-- checked by docs/examples.py -->"
END = "__origami_crawl_example_end__"
# Longest one command may take, seconds: an example that hangs fails instead.
COMMAND_S = 300


def examples(readme):
    """The checked blocks' (command, expected lines) in order, with their README line numbers."""
    lines = open(readme, encoding="utf-8").read().splitlines()
    out = []
    i = 0
    while i < len(lines):
        if lines[i].strip() != MARK:
            i += 1
            continue
        if i + 1 >= len(lines) or lines[i + 1].strip() != "```sh":
            raise SystemExit(f"{readme}:{i + 1}: the mark must be followed by a ```sh block")
        i += 2
        while i < len(lines) and lines[i].strip() != "```":
            if lines[i].startswith("# "):
                if not out:
                    raise SystemExit(f"{readme}:{i + 1}: output before any command")
                out[-1][2].append(lines[i][2:])
                i += 1
                continue
            start = i
            command = lines[i]
            while command.endswith("\\") and i + 1 < len(lines):
                i += 1
                command = command + "\n" + lines[i]
            out.append((start + 1, command, []))
            i += 1
        i += 1
    return out


def pump(stream, into):
    """Every line of `stream` into the queue `into`, then "" at its end."""
    for line in iter(stream.readline, ""):
        into.put(line)
    into.put("")


def start_server(binary, db, log):
    proc = subprocess.Popen([binary, "serve", "--db", db, "--addr", "127.0.0.1:0", "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=log, text=True)
    line = proc.stdout.readline()
    m = re.search(r"listening on (?:http://)?([0-9.]+:[0-9]+)", line)
    if not m:
        proc.kill()
        raise SystemExit(f"the server did not start: {line!r}")
    return proc, m.group(1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--binary", default="target/release/origami-crawl")
    ap.add_argument("--update", action="store_true", help="write what the commands print into the files")
    ap.add_argument("files", nargs="*", default=["README.md"])
    a = ap.parse_args()
    root = os.getcwd()
    binary = os.path.abspath(a.binary)
    cases = [(f, *c) for f in a.files for c in examples(f)]
    for f in a.files:
        if not any(c[0] == f for c in cases):
            raise SystemExit(f"no checked examples in {f}")
    printed = {}
    work = tempfile.mkdtemp(prefix="origami-crawl-examples-")
    bindir = os.path.join(work, "bin")
    os.makedirs(bindir)
    os.symlink(binary, os.path.join(bindir, "origami-crawl"))
    os.symlink(os.path.join(root, "examples"), os.path.join(work, "examples"))
    log = open(os.path.join(work, "serve.log"), "w")
    server, addr = start_server(binary, os.path.join(work, "serve.db"), log)
    env = dict(os.environ, PATH=bindir + os.pathsep + os.environ["PATH"], ORIGAMI_CRAWL_DB=os.path.join(work, "cli.db"))
    errors = open(os.path.join(work, "stderr.log"), "w+")
    shell = subprocess.Popen(["bash", "--noprofile", "--norc"], cwd=work, env=env, stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, stderr=errors, text=True)
    lines = queue.Queue()
    threading.Thread(target=pump, args=(shell.stdout, lines), daemon=True).start()
    failed = 0
    try:
        for file, line, command, expected in cases:
            run = command.replace("localhost:8080", addr)
            t0 = time.time()
            # No command reads the shell's input (this script's), and the mark comes on a line
            # of its own, even after output without a final newline.
            shell.stdin.write(f"{{ {run}\n}} </dev/null\nprintf '\\n%s\\n' {END}\n")
            shell.stdin.flush()
            got = []
            while True:
                try:
                    out = lines.get(timeout=COMMAND_S)
                except queue.Empty:
                    raise SystemExit(f"{file}:{line}: no end after {COMMAND_S} s:\n  {command}")
                if out == "":
                    raise SystemExit(f"{file}:{line}: the shell ended at\n  {command}")
                if out.rstrip("\n") == END:
                    break
                got.append(out.rstrip("\n"))
            # The newline before the mark ends the last line; a line of its own if that had ended.
            if got and got[-1] == "":
                got.pop()
            printed[(file, line)] = got
            if got != expected and not a.update:
                failed += 1
                errors.seek(0)
                said = errors.read().strip().splitlines()[-5:]
                print(f"{file}:{line}: differs\n  $ {command}\n  the file shows:", file=sys.stderr)
                print("".join(f"    # {e}\n" for e in expected) or "    (nothing)", file=sys.stderr)
                print("  it printed:", file=sys.stderr)
                print("".join(f"    # {g}\n" for g in got) or "    (nothing)", file=sys.stderr)
                if said:
                    print("  its stderr ended:\n" + "".join(f"    {x}\n" for x in said), file=sys.stderr)
            else:
                print(f"ok ({time.time() - t0:.1f} s): {command.splitlines()[0][:100]}", flush=True)
    finally:
        shell.stdin.close()
        shell.wait(timeout=30)
        errors.close()
        server.terminate()
        server.wait(timeout=30)
        log.close()
        shutil.rmtree(work, ignore_errors=True)
    if a.update:
        for f in a.files:
            update(f, {line: got for (g, line), got in printed.items() if g == f})
        print(f"wrote what {len(cases)} examples print into {', '.join(a.files)}")
        return 0
    if failed:
        print(f"{failed} of {len(cases)} examples differ from what they print", file=sys.stderr)
        return 1
    print(f"all {len(cases)} examples print what {', '.join(a.files)} show")
    return 0


def update(path, printed):
    """Rewrites the `# ` lines after each checked command (by its line number) with `printed`."""
    lines = open(path, encoding="utf-8").read().splitlines()
    out = []
    i = 0
    while i < len(lines):
        out.append(lines[i])
        number = i + 1
        i += 1
        if number in printed:
            while out[-1].endswith("\\") and i < len(lines):
                out.append(lines[i])
                i += 1
            while i < len(lines) and lines[i].startswith("# "):
                i += 1
            out.extend(f"# {g}" for g in printed[number])
    open(path, "w", encoding="utf-8").write("\n".join(out) + "\n")


if __name__ == "__main__":
    sys.exit(main())
