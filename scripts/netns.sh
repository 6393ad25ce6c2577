#!/usr/bin/env bash
# Two network namespaces joined by a veth pair, for testing Zenoh across "hosts" (needs root).
#   bash scripts/netns.sh up PREFIX    -> (re)creates ${PREFIX}a (SUBNET.1/24) and ${PREFIX}b (SUBNET.2/24)
#   bash scripts/netns.sh down PREFIX  -> removes them (idempotent)
#   bash scripts/netns.sh cut PREFIX   -> veth link down (simulated link loss); heal PREFIX -> back up
#   bash scripts/netns.sh netem PREFIX ARGS... -> tc netem ARGS on both ends (each direction's egress),
#     e.g. `netem PREFIX delay 30ms 10ms loss 2%` (needs the kernel's sch_netem); clear PREFIX -> removes it
# SUBNET is GADP_NETNS_SUBNET (default 10.77.0), so parallel runs can use distinct subnets.
set -euo pipefail

usage="usage: netns.sh up|down|cut|heal|clear PREFIX, netns.sh netem PREFIX ARGS..."
cmd=${1:?$usage}
p=${2:?$usage}
subnet=${GADP_NETNS_SUBNET:-10.77.0}
a="${p}a" b="${p}b"
# veth names are limited to 15 chars: derive short ones from the prefix.
va="v${p:0:12}a" vb="v${p:0:12}b"

case "$cmd" in
  up)
    bash "$0" down "$p"  # start clean (a previous run may have left them)
    ip netns add "$a"
    ip netns add "$b"
    ip link add "$va" netns "$a" type veth peer name "$vb" netns "$b"
    ip -n "$a" addr add "$subnet.1/24" dev "$va"
    ip -n "$b" addr add "$subnet.2/24" dev "$vb"
    for ns in "$a" "$b"; do ip -n "$ns" link set lo up; done
    ip -n "$a" link set "$va" up
    ip -n "$b" link set "$vb" up
    ;;
  down)
    for ns in "$a" "$b"; do ip netns del "$ns" 2>/dev/null || true; done
    ;;
  cut)  ip -n "$a" link set "$va" down ;;
  heal) ip -n "$a" link set "$va" up ;;
  netem)
    shift 2
    tc -n "$a" qdisc replace dev "$va" root netem "$@"
    tc -n "$b" qdisc replace dev "$vb" root netem "$@"
    ;;
  clear)
    tc -n "$a" qdisc del dev "$va" root 2>/dev/null || true
    tc -n "$b" qdisc del dev "$vb" root 2>/dev/null || true
    ;;
  *) echo "netns.sh: unknown command '$cmd' (up|down|cut|heal|netem|clear)" >&2; exit 2 ;;
esac
