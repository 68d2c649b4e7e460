#!/usr/bin/env bash
# Installs the Debian 12 packages Shoal builds and tests with, and nothing else.
# Idempotent: packages already present are skipped, so `make run` and `make test`
# call it every time at no cost. Uses sudo when not run as root.
set -euo pipefail

# Build and runtime libraries of the design card, the unit-test framework (Check and its
# subunit dependency, whose pkg-config file Check's links against) and the tools the
# tests and benchmarks use.
PKGS=(build-essential pkg-config
      libjansson-dev libmicrohttpd-dev libsqlite3-dev sqlite3 libwebsockets-dev
      check libsubunit-dev valgrind wrk)

missing=()
for p in "${PKGS[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done

if [ ${#missing[@]} -eq 0 ]; then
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
