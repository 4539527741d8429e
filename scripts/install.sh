#!/bin/sh
# make install / make uninstall (Makefile). Usage:
#   install.sh install ROOT < LIST      LIST: lines "MODE SOURCE DEST", DEST relative to
#                                       ROOT ($(DESTDIR)$(PREFIX)); MODE 644, 755 or "link"
#                                       (SOURCE is then the symlink's target)
#   install.sh uninstall ROOT
# install copies each file (through a temporary name and a rename, so that a running
# program keeps its old copy) and records every file and every directory it created in
# ROOT/share/gaitsim/install-manifest.txt; uninstall removes exactly those, files first,
# then the directories it created, deepest first, when they are empty.
set -eu
mode=$1; root=$2
manifest="$root/share/gaitsim/install-manifest.txt"

record=$(mktemp)
trap 'rm -f "$record"' EXIT

mkdirs() { # creates $1 and its missing parents, recording the new ones
    d=$1; new=""
    while [ ! -d "$d" ]; do new="$d $new"; d=$(dirname "$d"); done
    for n in $new; do mkdir "$n"; echo "dir ${n#"$root"/}" >> "$record"; done
}

case $mode in
install)
    if [ -f "$manifest" ]; then sh "$0" uninstall "$root"; fi
    mkdir -p "$root" # ROOT itself stays at uninstall
    mkdirs "$root/share/gaitsim"
    while read -r how src dest; do
        [ -n "$how" ] || continue
        mkdirs "$root/$(dirname "$dest")"
        if [ "$how" = link ]; then
            ln -sfn "$src" "$root/$dest"
        else
            cp "$src" "$root/$dest.tmp.$$"
            chmod "$how" "$root/$dest.tmp.$$"
            mv -f "$root/$dest.tmp.$$" "$root/$dest"
        fi
        echo "file $dest" >> "$record"
    done
    echo "file share/gaitsim/install-manifest.txt" >> "$record"
    cp "$record" "$manifest.tmp.$$" && mv -f "$manifest.tmp.$$" "$manifest"
    echo "gaitsim: installed $(grep -c '^file ' "$manifest") files under $root"
    ;;
uninstall)
    if [ ! -f "$manifest" ]; then
        echo "gaitsim: nothing to uninstall: no $manifest" >&2; exit 1
    fi
    cp "$manifest" "$record"
    grep '^file ' "$record" | cut -c6- | while read -r f; do rm -f "$root/$f"; done
    grep '^dir ' "$record" | cut -c5- | awk '{ print length($0) " " $0 }' | sort -rn | cut -d' ' -f2- |
        while read -r d; do rmdir "$root/$d" 2>/dev/null || true; done
    echo "gaitsim: removed $(grep -c '^file ' "$record") files from $root"
    ;;
*) echo "install.sh: install or uninstall, not '$mode'" >&2; exit 2 ;;
esac
