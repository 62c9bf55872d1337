#!/usr/bin/env python3
"""The README and the docs say only what resolves.

Usage: readme_links.py DRIVETRAIN_BINARY REPO_ROOT

Checks, in README.md, docs/**/*.md, docker/README.md and tests/README.md:
- every relative Markdown link names a file or folder that exists (relative to the page), and
  every #anchor (in the same page or another) names a heading of that page, slugged as GitHub
  does (lower case, punctuation but '-' and '_' dropped, spaces to '-');
- every command line in a ```sh block of README.md that runs `drivetrain SUB ...` (or a path
  ending in /drivetrain) names a subcommand of `drivetrain --help`, and each of its --options
  is one that `drivetrain SUB --help` lists; every ./scripts/NAME it runs exists.
Prints one line per problem and exits 1 if there is any.
"""
import os
import re
import subprocess
import sys

binary, root = sys.argv[1], sys.argv[2]
problems = []


def slug(heading):
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)  # keeps letters, digits, '_', '-', spaces
    return s.replace(" ", "-")


def anchors(path):
    out, fence = set(), False
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("```"):
                fence = not fence
            elif not fence and line.startswith("#"):
                out.add(slug(line.lstrip("#")))
    return out


pages = [os.path.join(root, "README.md"), os.path.join(root, "docker", "README.md"),
         os.path.join(root, "tests", "README.md")]
for d, _, files in os.walk(os.path.join(root, "docs")):
    pages += [os.path.join(d, f) for f in sorted(files) if f.endswith(".md")]

link = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
for page in pages:
    rel = os.path.relpath(page, root)
    fence = False
    with open(page, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            if line.startswith("```"):
                fence = not fence
                continue
            if fence:
                continue
            for target in link.findall(line):
                if re.match(r"^[a-z]+:", target):
                    continue  # http:, mailto: ...
                path, _, frag = target.partition("#")
                dest = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path else page
                if not os.path.exists(dest):
                    problems.append(f"{rel}:{n}: link to {target}: {path} does not exist")
                    continue
                if frag and dest.endswith(".md") and frag not in anchors(dest):
                    problems.append(f"{rel}:{n}: link to {target}: no heading #{frag}")


def run(args):
    p = subprocess.run(args, capture_output=True, text=True)
    return p.stdout + p.stderr


top = run([binary, "--help"])
subs = set(re.findall(r"^  ([a-z]+) ", top, re.M))
if not subs:
    problems.append("drivetrain --help lists no subcommands")
helps = {}
readme = os.path.join(root, "README.md")
with open(readme, encoding="utf-8") as f:
    text = f.read()
blocks = re.findall(r"```sh\n(.*?)```", text, re.S)
for block in blocks:
    joined = block.replace("\\\n", " ")
    for line in joined.split("\n"):
        code = line.split(" #")[0]
        for cmd in re.split(r";|&&|\|", code):
            words = cmd.split()
            for i, w in enumerate(words):
                if w.startswith("./scripts/") and not os.path.exists(os.path.join(root, w)):
                    problems.append(f"README.md: {w} does not exist")
            if not words or not (words[0] == "drivetrain" or words[0].endswith("/drivetrain")):
                continue
            if len(words) < 2 or words[1] not in subs:
                problems.append(f"README.md: `{cmd.strip()}`: no such subcommand")
                continue
            sub = words[1]
            if sub not in helps:
                helps[sub] = run([binary, sub, "--help"])
            for w in words[2:]:
                opt = w.split("=")[0]
                if opt.startswith("--") and not re.search(re.escape(opt) + r"\b", helps[sub]):
                    problems.append(f"README.md: `{cmd.strip()}`: {sub} has no option {opt}")

for p in problems:
    print(p)
print(f"readme_links: {len(pages)} pages, {len(blocks)} command blocks, {len(problems)} problems")
sys.exit(1 if problems else 0)
