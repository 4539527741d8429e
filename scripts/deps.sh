#!/bin/sh
# Installs the Debian 12 packages gaitsim builds against, when any is missing.
# As root it runs apt-get; otherwise it prints the exact command and fails.
# Extra package names given as arguments are added (make bench adds libopenblas-dev).
PKGS="pkg-config libode-dev libsundials-dev liblcm-dev liblcm-bin libglib2.0-dev libxml2-dev libopenmpi-dev openmpi-bin $*"
missing=""
for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
echo "gaitsim: missing Debian packages:$missing"
if [ "$(id -u)" = 0 ]; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q && apt-get install -y -q --no-install-recommends $missing || {
        echo "gaitsim: apt-get failed to install:$missing" >&2; exit 1; }
else
    echo "gaitsim: run as root:  sudo apt-get install -y$missing" >&2
    exit 1
fi
