#!/bin/sh
# UDP multicast test that stays on the machine, run by build/tests/test_lcm:
#   sh tests/lcm_netns.sh PUBLISHER MONITOR OUTDIR
# Inside a private network namespace (unshare -n: only lo, brought up, with a multicast
# route), lcm-logger and gaitsim-monitor --log listen while PUBLISHER --publish URL PREFIX
# streams a synthetic run; then lcm-logplayer plays the monitor's log to a second monitor.
# Leaves OUTDIR/monitor.out, monitor.lcm, logger.lcm, replayed.out.
# Exit 77 with a "skipped:" line where network namespaces are not permitted.
set -u
pub=$1 mon=$2 out=$3
url='udpm://239.255.76.67:7667?ttl=0'
prefix=NSTEST

if [ "${GS_NETNS_INSIDE:-}" != 1 ]; then
    if ! command -v unshare >/dev/null 2>&1; then
        echo "skipped: unshare(1) is not installed"; exit 77
    fi
    # As root a network namespace alone; otherwise inside a user namespace, where allowed.
    if unshare -n true 2>/dev/null; then how=-n
    elif unshare -rn true 2>/dev/null; then how=-rn
    else
        echo "skipped: network namespaces are not permitted here (unshare -n and unshare -rn failed)"
        exit 77
    fi
    GS_NETNS_INSIDE=1 exec unshare $how sh "$0" "$@"
fi

ip link set lo up || { echo "cannot bring lo up in the namespace"; exit 1; }
"$pub" --open-without-route 2>/dev/null || exit 1
ip route add 224.0.0.0/4 dev lo || { echo "cannot add the multicast route on lo"; exit 1; }
"$pub" --lose-route "$url" 2>/dev/null || exit 1      # deletes the route: add it again
ip route add 224.0.0.0/4 dev lo || { echo "cannot add the multicast route on lo"; exit 1; }

logger_pid=
if command -v lcm-logger >/dev/null 2>&1; then
    lcm-logger --lcm-url="$url" -c "$prefix/.*" -f -q "$out/logger.lcm" >"$out/logger.out" 2>&1 &
    logger_pid=$!
else
    echo "lcm-logger is not installed (liblcm-bin)"; exit 1
fi
# The publisher describes its model, then waits for a model request: gaitsim-monitor,
# started after it like a late subscriber, asks for the model and so starts the run.
"$pub" --publish "$url" "$prefix" >"$out/publisher.out" 2>&1 &
pub_pid=$!
sleep 0.3
"$mon" --lcm "$url" --prefix "$prefix" --plain --log "$out/monitor.lcm" --until-end --duration 20 \
    >"$out/monitor.out" 2>&1 &
mon_pid=$!
wait "$pub_pid"; pub_rc=$?
wait "$mon_pid"; mon_rc=$?
sleep 0.2
kill -INT "$logger_pid" 2>/dev/null; wait "$logger_pid"
# lcm-logplayer plays the monitor's log back; a second monitor receives the run again.
"$mon" --lcm "$url" --prefix "$prefix" --plain --until-end --duration 20 >"$out/replayed.out" 2>&1 &
mon2_pid=$!
sleep 0.3
lcm-logplayer --lcm-url="$url" -s 4 "$out/monitor.lcm" >"$out/logplayer.out" 2>&1; play_rc=$?
wait "$mon2_pid"; mon2_rc=$?
cat "$out/publisher.out" "$out/monitor.out"
echo "replayed by lcm-logplayer: $(grep '^received' "$out/replayed.out")"
echo "publisher exit $pub_rc, monitor exit $mon_rc, lcm-logplayer exit $play_rc, second monitor exit $mon2_rc"
[ "$pub_rc" -eq 0 ] && [ "$mon_rc" -eq 0 ] && [ "$play_rc" -eq 0 ] && [ "$mon2_rc" -eq 0 ]
