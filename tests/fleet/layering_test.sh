#!/usr/bin/env bash
# The fleet's place in the dependency order (fleet/README.md): fleet may use core, storage, processing
# and capture, and ui uses it; nothing below it includes a fleet header or links its client libraries
# (libpqxx, libpq, libcurl), and it includes no ui header. Prints each offending line; fails if any.
set -uo pipefail
root="${1:?usage: layering_test.sh SOURCE_DIR [BUILD_DIR]}"
build="${2:-}"
status=0
below=$(grep -rn --include='*.h' --include='*.cpp' --include='*.hpp' '#include [<"]facestation/fleet/' \
  "$root/core" "$root/processing" "$root/sim" "$root/drivers" "$root/storage" "$root/capture")
if [ -n "$below" ]; then
  echo "a module below the fleet includes a fleet header:"; echo "$below"; status=1
fi
libs=$(grep -n 'PQXX\|libpq\|CURL\|facestation::fleet' "$root/core/CMakeLists.txt" "$root/processing/CMakeLists.txt" \
  "$root/sim/CMakeLists.txt" "$root/drivers/CMakeLists.txt" "$root/storage/CMakeLists.txt" "$root/capture/CMakeLists.txt")
if [ -n "$libs" ]; then
  echo "a module below the fleet links the fleet or its client libraries:"; echo "$libs"; status=1
fi
raw=$(grep -rn --include='*.h' --include='*.cpp' '#include <libpq-fe.h>\|#include <sqlite3.h>' "$root/fleet")
if [ -n "$raw" ]; then
  echo "the fleet uses a client library's C API directly (libpqxx and storage's sqlite_db.h are the ones):"; echo "$raw"; status=1
fi
up=$(grep -rn --include='*.h' --include='*.cpp' '#include [<"]facestation/\(ui\|server\)/\|#include "\.\./' "$root/fleet")
if [ -n "$up" ]; then
  echo "the fleet includes a ui header:"; echo "$up"; status=1
fi
# faces sits between processing/storage and ui: it never reaches up into capture, drivers, sim, the
# fleet or ui, and no module outside ui includes a ui header (ui/ holds commands, server, front end only).
faces_up=$(grep -rn --include='*.h' --include='*.cpp' \
  '#include [<"]facestation/\(capture\|drivers\|sim\|fleet\|ui\|server\)/\|#include "\.\./' "$root/faces")
if [ -n "$faces_up" ]; then
  echo "faces includes a header of a module above or beside it:"; echo "$faces_up"; status=1
fi
ui_out=$(grep -rn --include='*.h' --include='*.cpp' '#include [<"]facestation/\(ui\|server\)/\|#include "\.\./\.\./src/' \
  "$root/core" "$root/processing" "$root/sim" "$root/drivers" "$root/storage" "$root/capture" "$root/faces" "$root/fleet" "$root/ui/server")
ui_out=$(printf '%s\n' "$ui_out" | grep -v '^$' | grep -v '^'"$root"'/ui/server/.*facestation/\(ui\|server\)/' || true)
if [ -n "$ui_out" ]; then
  echo "a header of ui/src is included from outside the commands:"; echo "$ui_out"; status=1
fi
# Code says where its facts come from in words a reader has (the paper, a device's specification), not
# by issue numbers or a reference file that lives outside the repository.
cites=$(grep -rn --include='*.h' --include='*.cpp' --include='*.hpp' --include='CMakeLists.txt' \
  'FACTS\.md\|[Ii]ssue [0-9]' "$root/core" "$root/processing" "$root/sim" "$root/drivers" "$root/storage" \
  "$root/capture" "$root/faces" "$root/fleet" "$root/ui" "$root/tests" "$root/bench" 2>/dev/null | grep -v '/node_modules/' || true)
if [ -n "$cites" ]; then
  echo "a comment cites an issue number or the reference file outside the repository:"; echo "$cites"; status=1
fi
# JSON is spoken at the edges (storage's files and tables, the fleet, ui): core's and capture's public
# headers hold typed values only (capture::Event's detail, Enrolment's state as text).
json_pub=$(grep -rn --include='*.h' --include='*.hpp' '#include [<"]nlohmann/' "$root/core/include" "$root/capture/include")
if [ -n "$json_pub" ]; then
  echo "a public header of core or capture includes nlohmann::json:"; echo "$json_pub"; status=1
fi
# The geometry's tests link no library of a part they do not use: dlib (photo), tinygltf (gltf) and
# espeak-ng (speech) have targets of their own, and PCL comes without the VTK and Qt it can drag in.
# Read from the link lines CMake generated.
if [ -n "$build" ]; then
  [ -f "$build/build.ninja" ] || { echo "no $build/build.ninja: configure with Ninja first"; exit 1; }
  for t in tests/processing/processing_tests tests/processing/face_quality_tests tests/processing/refinement_tests; do
    line=$(grep -m1 "^build $t " "$build/build.ninja")
    [ -n "$line" ] || { echo "no link line for $t in $build/build.ninja"; status=1; continue; }
    extra=$(printf '%s\n' "$line" | tr ' ' '\n' | grep -o 'libdlib[^/]*$\|libtinygltf[^/]*$\|libespeak[^/]*$\|libvtk[^/]*$\|libQt5[^/]*$' | sort -u)
    if [ -n "$extra" ]; then
      echo "$t links a library of another part:"; echo "$extra"; status=1
    fi
  done
fi
[ $status -eq 0 ] && echo "fleet layering: ok"
exit $status
