#!/usr/bin/env bash
# The system packages the tests start for real (make test runs this first): Debian's
# chromium (the dashboard, the API reference pages and the HTML report are rendered in
# it headless) and the PostgreSQL server binaries (every service test also runs on a
# throwaway cluster on a loopback port, tests/postgres.py). Installed when missing and
# this runs as root (CI, a fresh container); otherwise the exact line to run is printed.
set -euo pipefail
need=()
command -v chromium >/dev/null 2>&1 || need+=(chromium)
ls /usr/lib/postgresql/*/bin/pg_ctl >/dev/null 2>&1 || need+=(postgresql)
[ ${#need[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
  echo "make test needs Debian's ${need[*]}: sudo apt-get install -y ${need[*]}" >&2
  exit 2
fi
echo "installing ${need[*]} (Debian packages) for the tests" >&2
apt-get update -qq
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
