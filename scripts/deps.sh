#!/bin/sh
# Install (as root) or name (otherwise) the Debian 12 packages smc needs.
# Exits 0 when everything is present, non-zero when something is missing and
# could not be installed.
set -u
PKGS="build-essential pkg-config libsundials-dev libgsl-dev libinih-dev libcriterion-dev gnuplot-nox valgrind openmpi-bin libopenmpi-dev python3 clang libclang-rt-14-dev"
missing=""
for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" -eq 0 ]; then
    echo "smc: installing missing Debian packages:$missing" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >&2 && apt-get install -y -qq --no-install-recommends $missing >&2 && exit 0
    echo "smc: apt-get failed; install by hand: apt-get install$missing" >&2
    exit 1
fi
echo "smc: missing Debian packages. Run as root:" >&2
echo "  apt-get update && apt-get install -y$missing" >&2
exit 1
