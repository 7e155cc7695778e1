#!/usr/bin/env bash
# The fleet scripts' own promises, on the fixture's live cluster: pg-up and ceph-up run again are
# no-ops (same PIDs), and a pg-up that cannot start (its port taken) fails and leaves no process and
# no PID file behind. Prints "N passed, N failed".
set -uo pipefail
envfile="$1"
. "$envfile"
pass=0; fail=0
check() { if eval "$2"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAILED: $1" >&2; fi; }

pg_dir="$FACESTATION_FLEET_DIR/pg"; ceph_dir="$FACESTATION_CEPH_DIR"
. "$pg_dir/pg.env"
pg_pid=$(cat "$pg_dir/pg.pid"); osd_pid=$(cat "$ceph_dir/run/osd.0.pid")
base=$(cat "$FACESTATION_FLEET_DIR/ports")

bash "$FACESTATION_FLEET_SCRIPTS/pg-up" "$pg_dir" "$FACESTATION_PG_PORT" 2>/dev/null
check "pg-up again exits 0" '[ $? = 0 ]'
check "pg-up again keeps the server" '[ "$(cat "$pg_dir/pg.pid")" = "$pg_pid" ] && kill -0 "$pg_pid"'
bash "$FACESTATION_FLEET_SCRIPTS/ceph-up" "$ceph_dir" "$base" 2>/dev/null
check "ceph-up again exits 0" '[ $? = 0 ]'
check "ceph-up again keeps the OSD" '[ "$(cat "$ceph_dir/run/osd.0.pid")" = "$osd_pid" ] && kill -0 "$osd_pid"'

scratch="$FACESTATION_FLEET_DIR/scratch-pg"
rm -rf "$scratch"
bash "$FACESTATION_FLEET_SCRIPTS/pg-up" "$scratch" "$FACESTATION_PG_PORT" >/dev/null 2>&1
rc=$?
check "pg-up on a taken port fails" '[ "$rc" != 0 ]'
check "a failed pg-up leaves no PID file" '[ ! -f "$scratch/pg.pid" ]'
check "a failed pg-up leaves no server" '! pgrep -f -- "-D $scratch/data" >/dev/null'
bash "$FACESTATION_FLEET_SCRIPTS/pg-down" "$scratch"
check "pg-down of nothing exits 0" '[ $? = 0 ]'
rm -rf "$scratch"
echo "$pass passed, $fail failed"
[ "$fail" = 0 ]
