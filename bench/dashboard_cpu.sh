#!/bin/sh
# The dashboard's own CPU (docs/performance.md): a set under `hubwatch up --plain` on its own
# prefix, `hubwatch top` attached in a 120x40 tmux pane (own tmux socket) for 20 s, the top
# process's user+system ticks from /proc/<pid>/stat at both ends; then one text frame
# (`top --once 100x30`, the README's capture) to $CAPTURE. Needs tmux, bc and a release build.
#   sh bench/dashboard_cpu.sh            (B=target/release P=dashcpu_ CAPTURE=/tmp/hubwatch-capture.txt)
set -eu
B=${B:-target/release}
P=${P:-dashcpu_}
CAPTURE=${CAPTURE:-/tmp/hubwatch-capture.txt}
SOCK=hubwatch-dashcpu-$$
HUBWATCH_PREFIX=$P "$B/hubwatch" up --plain --duration 60 >/dev/null 2>&1 &
UP=$!
trap 'tmux -L $SOCK kill-server 2>/dev/null || true; kill -INT $UP 2>/dev/null || true' EXIT
sleep 6
tmux -L "$SOCK" new-session -d -s t -x 120 -y 40 "env HUBWATCH_PREFIX=$P $B/hubwatch top; sleep 30"
sleep 3
SH=$(tmux -L "$SOCK" display -p -t t '#{pane_pid}')
TOP=$(cat /proc/"$SH"/task/*/children | tr ' ' '\n' | grep -v '^$' | head -1)
TCK=$(getconf CLK_TCK)
t0=$(awk '{print $14+$15}' /proc/"$TOP"/stat); w0=$(date +%s.%N)
sleep 20
t1=$(awk '{print $14+$15}' /proc/"$TOP"/stat); w1=$(date +%s.%N)
echo "hubwatch top (pid $TOP): $(echo "($t1-$t0)/$TCK" | bc -l | cut -c1-5) s CPU in $(echo "$w1-$w0" | bc -l | cut -c1-6) s = $(echo "100*($t1-$t0)/$TCK/($w1-$w0)" | bc -l | cut -c1-4) % of one core"
HUBWATCH_PREFIX=$P "$B/hubwatch" top --once 100x30 --seconds 1.5 >"$CAPTURE"
echo "capture: $CAPTURE"
tmux -L "$SOCK" kill-server
kill -INT $UP; wait $UP || true
trap - EXIT
