#!/usr/bin/env bash
# The namespace scripts' own promises (scripts/fleet/netns-up, netns-down): a run's namespaces and links
# are made and removed; a failed netns-up leaves nothing; --stale removes the namespaces of a run whose
# owner is gone, stopping (by PID) a process left inside, and keeps those of a live owner; netns-down
# twice is fine. Prints "N passed, N failed"; exit 77 (skipped) without root.
set -uo pipefail
[ "$(id -u)" -eq 0 ] && ip netns list >/dev/null 2>&1 || { echo "skipped (needs root)"; exit 77; }
scripts="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../../scripts/fleet" && pwd)"
pass=0; fail=0
check() { if eval "$2"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAILED: $1" >&2; fi; }
ns_count() { ip netns list | grep -c "^fs-$1-" || true; }
work="$(mktemp -d /tmp/fs-netns-test.XXXXXX)"
owner_pid=""; left_pid=""
cleanup() {
  [ -n "$owner_pid" ] && kill "$owner_pid" 2>/dev/null
  [ -n "$left_pid" ] && kill "$left_pid" 2>/dev/null
  for d in "$work"/*; do [ -d "$d" ] && bash "$scripts/netns-down" "$d" 2>/dev/null; done
  rm -rf "$work"
}
trap cleanup EXIT

# A run owned by this shell: made, reachable by name, kept by --stale, then removed.
bash "$scripts/netns-up" --owner $$ "$work/a" h1 h2 2>/dev/null
check "netns-up exits 0" '[ $? = 0 ]'
. "$work/a/netns.env"; a_id=$FACESTATION_NETNS_ID
check "a namespace per host and the hub" '[ "$(ns_count "$a_id")" = 3 ]'
check "each host has its address" 'ip -n "$FACESTATION_NETNS_H2" -br addr show eth0 | grep -q "10.77.0.11/24"'
check "the hub bridges both" '[ "$(ip -n fs-$a_id-hub -br link show master br0 | wc -l)" = 2 ]'
bash "$scripts/netns-down" --stale 2>/dev/null
check "--stale keeps a live owner's run" '[ "$(ns_count "$a_id")" = 3 ]'

# A run whose owner dies, with a process left inside one of its namespaces.
sleep 300 & owner_pid=$!
bash "$scripts/netns-up" --owner "$owner_pid" "$work/b" h1 2>/dev/null
b_id=$(sed -n 's/^FACESTATION_NETNS_ID=//p' "$work/b/netns.env")
ip netns exec "fs-$b_id-h1" sleep 300 & left_pid=$!
sleep 0.3
kill "$owner_pid"; wait "$owner_pid" 2>/dev/null; owner_pid=""
bash "$scripts/netns-down" --stale 2>/dev/null
check "--stale removes a dead owner's run" '[ "$(ns_count "$b_id")" = 0 ]'
check "--stale stops the process left inside" '! kill -0 "$left_pid" 2>/dev/null'
wait "$left_pid" 2>/dev/null; left_pid=""
check "--stale keeps the live run still" '[ "$(ns_count "$a_id")" = 3 ]'

bash "$scripts/netns-down" "$work/a"
check "netns-down removes the run" '[ "$(ns_count "$a_id")" = 0 ] && [ ! -f "/run/facestation/netns/$a_id" ]'
bash "$scripts/netns-down" "$work/a"
check "netns-down twice exits 0" '[ $? = 0 ]'

# A failed netns-up leaves nothing: refused up front (a bad host name), or half-way (a host twice: its
# second namespace cannot be made after the hub and the first are).
before=$(ip netns list | grep -c '^fs-' || true)
bash "$scripts/netns-up" --owner $$ "$work/c" ok Bad 2>/dev/null
check "a bad host name fails" '[ $? != 0 ]'
bash "$scripts/netns-up" --owner $$ "$work/d" h1 h1 2>/dev/null
check "a host twice fails" '[ $? != 0 ]'
check "and neither leaves a namespace" '[ "$(ip netns list | grep -c "^fs-" || true)" = "$before" ]'
check "nor a record" '[ ! -f "$work/d/netns.env" ]'
echo "$pass passed, $fail failed"
[ "$fail" = 0 ]
