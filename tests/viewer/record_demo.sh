#!/usr/bin/env bash
# The fixture of the viewer tests: `hcm demo --record` on the default cell, long enough that the worker walks
# into the danger area and the parcel stands on a planned path (4 commands, about 40 s simulated).
# Exit 1 of the demo (acceptance not met: parts left after 4 commands) is a result; other codes fail.
set -uo pipefail
mkdir -p "$(dirname "$HCM_RECORDING")"
"$HCM_BIN" demo --record "$HCM_RECORDING" --max-commands "${HCM_COMMANDS:-4}"
rc=$?
[ "$rc" -le 1 ] || exit "$rc"
test -s "$HCM_RECORDING"
