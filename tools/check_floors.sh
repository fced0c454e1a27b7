#!/usr/bin/env bash
# Install the lowest versions pyproject.toml admits for every direct dependency (core and the
# campaign and report extras) into a scratch venv, then run a smoke subset of the CLI with them:
# a short `run`, `ltl translate`, a 2-run campaign, and the campaign's report. A floor that is
# too low (a release that cannot import, or lacks an API barrierplan calls) fails here.
#
#   tools/check_floors.sh [WORKDIR]     (default: a fresh temporary folder; needs network to PyPI)
#
# uv does the resolution (`--resolution lowest-direct`: the floors of the listed requirements,
# the newest releases of what they pull in); pip cannot ask for lowest versions.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
WORK="${1:-$(mktemp -d)}"
mkdir -p "$WORK"
PY="${PYTHON:-python3}"
echo "check_floors: working in $WORK"

# uv, in a venv of its own (the floors' venv holds only what barrierplan asks for)
test -x "$WORK/uv/bin/uv" || { "$PY" -m venv "$WORK/uv" && "$WORK/uv/bin/pip" install -q uv; }
UV="$WORK/uv/bin/uv"

# the direct requirements: [project] dependencies plus the campaign and report extras
"$PY" - "$ROOT/pyproject.toml" > "$WORK/floors.in" <<'PYEOF'
import sys, tomllib
p = tomllib.load(open(sys.argv[1], "rb"))["project"]
for r in p["dependencies"] + p["optional-dependencies"]["campaign"] + p["optional-dependencies"]["report"]:
    print(r)
PYEOF
echo "check_floors: requirements:"; sed 's/^/  /' "$WORK/floors.in"

rm -rf "$WORK/venv"
"$UV" venv -q --python "$PY" "$WORK/venv"
VPY="$WORK/venv/bin/python"
"$UV" pip install -q --python "$VPY" --resolution lowest-direct -r "$WORK/floors.in"
# barrierplan itself from the checkout's sources, without touching the resolved versions
rm -rf "$WORK/dist"
"$VPY" -m pip --version >/dev/null 2>&1 || "$UV" pip install -q --python "$VPY" pip setuptools wheel
"$UV" pip install -q --python "$VPY" --no-deps "setuptools>=77" wheel
"$VPY" -m pip wheel -q --no-deps --no-build-isolation "$ROOT" -w "$WORK/dist"
"$UV" pip install -q --python "$VPY" --no-deps "$WORK"/dist/barrierplan-*.whl
echo "check_floors: installed:"
"$UV" pip freeze --python "$VPY" | grep -iE '^(numpy|scipy|jax|jaxlib|matplotlib|tomli-w|tomli_w|dask|distributed|pyarrow|cma|tqdm|plotly)==' | sed 's/^/  /'

BP="$WORK/venv/bin/barrierplan"
cd "$WORK"
rm -rf out
export JAX_ENABLE_X64=1 MPLBACKEND=Agg
set -x
"$BP" --version
"$BP" ltl translate "G(t1 -> F t2) & GF t1 & G !obstacle" >/dev/null
"$BP" example response | "$BP" run - --duration 30 --out out/run --quiet
SMALL="$ROOT/tests/campaign/data/small.toml"
"$BP" campaign "$SMALL" --runs 2 --duration 6 --chunk 2 --workers 1 \
  --falsify 4 --falsify-horizon 3 --checks safety --no-progress --out out/campaign
"$BP" campaign "$SMALL" --runs 2 --duration 3 --chunk 2 --executor dask --wind random \
  --checks safety --no-progress --out out/dask
test -d out/campaign/runs.parquet && test -s out/campaign/report.html && test -s out/run/report.html
grep -q '"method": "cma-es' out/campaign/campaign.json
test -d out/dask/runs.parquet
set +x
echo "check_floors: OK with the floors above"
