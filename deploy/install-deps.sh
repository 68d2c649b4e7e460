#!/usr/bin/env bash
# Installs what Shoal builds, runs and tests with: Debian 12 packages through apt-get,
# and the front-end libraries and the browser-test driver from npm at the versions
# package-lock.json pins (npm ci). Idempotent: what is present is skipped, so `make run`
# and `make test` call it every time at no cost. Uses sudo when not run as root.
set -euo pipefail

# Build and runtime libraries of the design card, the unit-test framework (Check and its
# subunit dependency, whose pkg-config file Check's links against), OpenMPI (shoal
# montecarlo under mpirun; openssh-client is how mpirun reaches other hosts, and a
# rehearsal test points it at one that does not answer) and the tools the tests,
# benchmarks and `make fuzz` (clang, for libFuzzer) use; gdal-bin's ogrinfo and ogr2ogr
# are the suite's independent reader of the GeoJSON and KML exports, curl and unzip
# fetch and read the zip of .plan files; Debian's python3 with shapely and pyproj
# measures plans against keep-outs; prometheus for its promtool, which the server suite
# runs on /metrics.
PKGS=(build-essential pkg-config
      libjansson-dev libmicrohttpd-dev libsqlite3-dev sqlite3 libwebsockets-dev
      check libsubunit-dev valgrind wrk clang
      prometheus
      openmpi-bin libopenmpi-dev openssh-client
      chromium gdal-bin curl unzip python3 python3-shapely python3-pyproj)
# Node.js runs npm and the browser tests; a machine may have it from elsewhere (with its
# own npm), and Debian's npm package would clash with that one.
command -v node >/dev/null 2>&1 || PKGS+=(nodejs)
command -v npm >/dev/null 2>&1 || PKGS+=(npm)

missing=()
for p in "${PKGS[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done

cd "$(dirname "$0")/.."
npm_deps() {
    # node_modules is current when npm wrote its own copy of the lock after ours
    if [ ! -f node_modules/.package-lock.json ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
        echo "install-deps: npm ci"
        npm ci --no-audit --no-fund --loglevel=error
    fi
}

if [ ${#missing[@]} -eq 0 ]; then
    npm_deps
    exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO="sudo"
    else
        echo "install-deps: need root or sudo to install: ${missing[*]}" >&2
        exit 1
    fi
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
npm_deps
