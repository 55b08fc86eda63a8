#!/usr/bin/env bash
# Verifies systemd/gaitd.service offline: `systemd-analyze verify` must print nothing, and the
# security exposure must be at most 3.0. The unit is checked as installed, with ExecStart pointed at
# a binary that exists here (verify insists that the command is executable).
set -euo pipefail
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
stand_in="$work/gaitd"
printf '#!/bin/sh\nexit 0\n' > "$stand_in"
chmod +x "$stand_in"
sed "s#/usr/local/bin/gaitd#$stand_in#" systemd/gaitd.service > "$work/gaitd.service"

output=$(systemd-analyze verify "$work/gaitd.service" 2>&1) || { echo "$output"; echo "systemd-analyze verify failed"; exit 1; }
if [ -n "$output" ]; then
  echo "$output"
  echo "systemd-analyze verify printed warnings (any output fails)"
  exit 1
fi
echo "verify: clean"

# systemd >= 254 takes a decimal threshold; older versions (252 here) take the exposure times ten.
if ! systemd-analyze security --offline=yes --threshold=3.0 "$work/gaitd.service" >"$work/security" 2>"$work/security.err"; then
  if grep -q "Failed to parse threshold" "$work/security.err"; then
    systemd-analyze security --offline=yes --threshold=30 "$work/gaitd.service" >"$work/security" 2>"$work/security.err" || {
      cat "$work/security" "$work/security.err"; echo "security exposure above 3.0"; exit 1; }
  else
    cat "$work/security" "$work/security.err"; echo "security exposure above 3.0"; exit 1
  fi
fi
grep "Overall exposure level" "$work/security"
