#!/usr/bin/env bash
# The package as a user gets it: `pip install .` into a fresh venv outside the checkout,
# then `geodesy demo` and the service with GEODESY_LOAD_SAMPLES=1, both run from another
# directory, so that the sample data can only come from inside the installed package.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
server=""
cleanup() {
  [ -n "$server" ] && kill "$server" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check "$root" 2>&1 | grep -v '^WARNING: Location' || true
cd "$work"
"$work/venv/bin/geodesy" demo -o demo.html
grep -q "Deformation Istanbul 1997-10 -&gt; Istanbul 1998-03" demo.html
# the `series` command (an entry point) on a series shipped inside the package
mxtm=$("$work/venv/bin/python" -c 'from geodesy.samples import sample; print(sample("timeseries/MXTM.NA.tenv3"))')
"$work/venv/bin/geodesy" series fit "$mxtm" --noise white --json >series.json
grep -q '"station": "MXTM"' series.json
port=$((20000 + RANDOM % 20000))
GEODESY_LOAD_SAMPLES=1 GEODESY_DATA_DIR="$work/var" \
  "$work/venv/bin/geodesy" serve --port "$port" >"$work/server.log" 2>&1 &
server=$!
for _ in $(seq 1 100); do
  curl -fsS "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && break
  sleep 0.2
done
n=$(curl -fsS "http://127.0.0.1:$port/v1/datasets" | "$work/venv/bin/python" -c 'import json, sys; print(len(json.load(sys.stdin)))')
expected=$("$work/venv/bin/python" -c 'from geodesy.samples import SAMPLE_DATASETS; print(len(SAMPLE_DATASETS))')
if [ "$n" != "$expected" ]; then
  echo "check_install: the service loaded $n sample datasets, expected $expected" >&2
  cat "$work/server.log" >&2
  exit 1
fi
# the dashboard's vendored charting and map libraries, and the API reference pages'
# Swagger UI and ReDoc, come from inside the package
for asset in static/vendor/uplot-1.6.32/uPlot.iife.min.js static/vendor/leaflet-1.9.4/leaflet.js \
  static/vendor/leaflet-1.9.4/images/layers.png static/dashboard.js \
  static/vendor/swagger-ui-5.36.0/swagger-ui-bundle.js static/vendor/redoc-2.5.2/redoc.standalone.js \
  docs redoc; do
  curl -fsS -o /dev/null "http://127.0.0.1:$port/$asset" || {
    echo "check_install: /$asset is not served by the installed package" >&2
    exit 1
  }
done
echo "check_install: pip install . in a fresh venv; geodesy demo and the service's samples work from $work"
