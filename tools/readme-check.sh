#!/usr/bin/env bash
# Every shell command the README gives runs as written (issue 32): the ```sh blocks, in order,
# from the repository root, with ../shared beside it, each failing the check on a non-zero
# exit. Only `cargo test ...` lines are left out: that is CI's own test step, which has just
# run (running it here would run the whole suite again). `out/` is made first, as a reader
# would; the README's paths file is data/paths_example.json, checked to be the JSON shown.
#
#     bash tools/readme-check.sh [--list]     # --list: print the commands only
set -euo pipefail
cd "$(dirname "$0")/.."
list=$(python3 - <<'PY'
import json, re, sys
text = open("README.md").read()
lines, block, cmds = text.split("\n"), None, []
pending = ""
for n, line in enumerate(lines, 1):
    if block is None:
        if line.startswith("```"):
            block = line[3:].strip()
        continue
    if line.startswith("```"):
        block = None
        continue
    if block != "sh":
        continue
    if pending:
        pending += "\n" + line
    else:
        pending, start = line, n
    if line.endswith("\\"):
        continue
    cmd, pending = pending.strip(), ""
    if cmd and not cmd.startswith("#") and not cmd.startswith("cargo test"):
        cmds.append((start, cmd))
# The README's paths file is the JSON it shows.
m = re.search(r"this one is `(data/paths_example\.json)`\):\n\n```json\n(.*?)\n```", text, re.S)
if not m:
    sys.exit("README.md: the paths file's JSON block (`this one is data/paths_example.json`) is gone")
if open(m.group(1)).read().strip() != m.group(2).strip():
    sys.exit(f"README.md: the JSON shown is not {m.group(1)}")
for start, cmd in cmds:
    print(json.dumps([start, cmd]))
PY
)
if [[ "${1:-}" == "--list" ]]; then
  printf '%s\n' "$list"
  exit 0
fi
mkdir -p out
# One shell for all of them, as a reader's terminal (a variable set in one line is used in the
# next); each command is echoed with its README line, and the first that fails stops it.
script=$(python3 - "$list" <<'PY'
import json, shlex, sys
rows = [json.loads(r) for r in sys.argv[1].splitlines() if r.strip()]
out = ["set -euo pipefail", "count=0"]
for line, cmd in rows:
    out.append('printf "[+%ss] " "$SECONDS"')
    out.append(f"echo {shlex.quote(f'-- README.md:{line}: {cmd}')}")
    out.append(f"readme_line={line}")
    out.append(cmd)
    out.append("count=$((count + 1))")
out.append('echo "README: all $count commands ran"')
print("\n".join(out))
PY
)
bash -c "trap 'echo \"README.md:\$readme_line: that command failed\" >&2' ERR; $script"
