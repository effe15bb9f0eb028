#!/usr/bin/env python3
"""Rewrites every fenced block of a README that starts with "Usage: mocap-X" with the output of
`build/bin/mocap-X --help`, so the documented help is the executables' own (the suite checks it:
Cli.HelpBlocksInTheReadmesAreTheExecutablesOwn). Usage: scripts/update-help-docs.py [BIN_DIR]"""
import pathlib, re, subprocess, sys

root = pathlib.Path(__file__).resolve().parent.parent
bindir = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else root / "build" / "bin")
for md in sorted(root.glob("**/*.md")):
    if any(p.startswith("build") for p in md.relative_to(root).parts):
        continue
    text = md.read_text()
    def repl(m):
        prog = m.group(2)
        out = subprocess.run([str(bindir / prog), "--help"], capture_output=True, text=True, check=True).stdout
        return m.group(1) + out + "```"
    new = re.sub(r"(```\n)(?=Usage: (mocap-[a-z-]+))Usage: (?:mocap-[a-z-]+).*?```", lambda m: repl(m), text, flags=re.S)
    if new != text:
        md.write_text(new)
        print("updated", md.relative_to(root))
