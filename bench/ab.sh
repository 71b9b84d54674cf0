#!/usr/bin/env bash
# Same-run A/B of two vkslam-bench binaries on one section: alternates them over N rounds (old
# first in odd rounds, new first in even ones, so drift of a shared machine hits both alike),
# then prints per row the median over rounds of each side's median and the ratio new/old.
#
#   bench/ab.sh [-n ROUNDS] [-s SECTION] [-k] --old "BIN ARGS..." --new "BIN ARGS..."
#
# SECTION: normals (normals-* and pyramid-* records), planes (planes-* records), odometry
# (odometry rows, median total ms per frame), registration (registration rows, nearest-neighbour
# queries, and the stage rows where a side has them). Each side keeps its own arguments (the
# binaries may differ in option syntax); the script appends only "--json FILE". -k keeps the
# run logs and JSON files (their folder is printed). Rows only one side has show "-".
set -euo pipefail

rounds=3
section=normals
keep=0
old=""
new=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    -n) rounds="$2"; shift 2 ;;
    -s) section="$2"; shift 2 ;;
    -k) keep=1; shift ;;
    --old) old="$2"; shift 2 ;;
    --new) new="$2"; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "ab.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$section" in normals|planes|odometry|registration) ;;
  *) echo "ab.sh: -s '$section': expected normals, planes, odometry or registration" >&2; exit 2 ;;
esac
if [[ -z "$old" || -z "$new" ]]; then
  echo "ab.sh: both --old \"BIN ARGS\" and --new \"BIN ARGS\" are needed" >&2; exit 2
fi
if ! [[ "$rounds" =~ ^[1-9][0-9]*$ ]]; then
  echo "ab.sh: -n '$rounds': expected a positive integer" >&2; exit 2
fi

work=$(mktemp -d)
if [[ $keep -eq 0 ]]; then trap 'rm -rf "$work"' EXIT; fi

run_side() {  # side round
  local side=$1 round=$2 cmd
  cmd=$([[ $side == old ]] && echo "$old" || echo "$new")
  local start=$SECONDS
  # shellcheck disable=SC2086  # the side's arguments are word-split on purpose
  if ! $cmd --json "$work/$side-$round.json" >"$work/$side-$round.log" 2>&1; then
    echo "ab.sh: the $side side failed in round $round (log: $work/$side-$round.log)" >&2
    tail -5 "$work/$side-$round.log" >&2
    trap - EXIT
    exit 1
  fi
  echo "round $round $side: $((SECONDS - start)) s" >&2
}

for ((r = 1; r <= rounds; r++)); do
  if ((r % 2 == 1)); then run_side old "$r"; run_side new "$r"
  else run_side new "$r"; run_side old "$r"; fi
done

python3 - "$work" "$rounds" "$section" <<'PY'
import json, statistics, sys
work, rounds, section = sys.argv[1], int(sys.argv[2]), sys.argv[3]

def rows(path):
    d = json.load(open(path))
    out = {}
    if section in ("normals", "planes"):
        prefixes = ("normals-", "pyramid-") if section == "normals" else ("planes-",)
        for r in d.get("records", []):
            if str(r.get("kernel", "")).startswith(prefixes) and "median_ms" in r:
                out[f'{r["kernel"]} {r["impl"]} {r["width"]}x{r["height"]}'] = r["median_ms"]
                reuse = r.get("reused_output")
                if reuse and "median_ms" in reuse:
                    out[f'{r["kernel"]} {r["impl"]} {r["width"]}x{r["height"]} reuse'] = \
                        reuse["median_ms"]
    elif section == "odometry":
        for r in d.get("odometry", {}).get("rows", []):
            out[f'{r["impl"]} {r["mode"]} total/frame'] = r.get("median_total_ms")
    else:
        reg = d.get("registration", {})
        for r in reg.get("registrations", []):
            out[f'{r["pair"]} {r["impl"]} {r["method"]}'] = r["median_ms"]
        for r in reg.get("nearest_neighbour", []):
            out[f'nn {r["impl"]} query'] = r["query_ms"]
            out[f'nn {r["impl"]} build'] = r["build_ms"]
        for r in reg.get("raw_scan_pipeline", []):
            out[f'raw-scan {r["method"]} {r["threads"]}t'] = r["median_ms"]
        for r in reg.get("stages", {}).get("rows", []):
            out[f'stages {r["pair"]} {r["impl"]} {r["method"]} total'] = r["total_ms"]
    return {k: v for k, v in out.items() if isinstance(v, (int, float))}

sides = {s: [rows(f"{work}/{s}-{r}.json") for r in range(1, rounds + 1)] for s in ("old", "new")}
keys = []
for s in ("old", "new"):
    for run in sides[s]:
        keys += [k for k in run if k not in keys]

def median(side, key):
    values = [run[key] for run in sides[side] if key in run]
    return statistics.median(values) if values else None

width = max([len(k) for k in keys] + [3])
print(f'{section}: medians over {rounds} rounds of each run\'s median (ms); ratio = new / old')
print(f'{"row":<{width}}  {"old ms":>10}  {"new ms":>10}  {"new/old":>8}')
for k in keys:
    o, n = median("old", k), median("new", k)
    ratio = f"{n / o:8.3f}" if o and n is not None else f'{"-":>8}'
    fo = f"{o:10.3f}" if o is not None else f'{"-":>10}'
    fn = f"{n:10.3f}" if n is not None else f'{"-":>10}'
    print(f"{k:<{width}}  {fo}  {fn}  {ratio}")
PY
if [[ $keep -eq 1 ]]; then echo "logs and JSON: $work" >&2; fi
