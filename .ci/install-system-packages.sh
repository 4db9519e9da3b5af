#!/usr/bin/env bash
# The Debian packages the tests use: mbpoll (an independent Modbus client, for the interop
# tests, tests/drivers/test_modbus_mbpoll.py) and chromium (the report's browser test,
# tests/report/test_browser.py). Idempotent: installs only what is missing; as root or
# through sudo.
set -euo pipefail
missing=()
command -v mbpoll >/dev/null 2>&1 || missing+=(mbpoll)
[ -x /usr/bin/chromium ] || missing+=(chromium)
if [ ${#missing[@]} -gt 0 ]; then
    as_root=()
    [ "$(id -u)" -eq 0 ] || as_root=(sudo)
    echo "installing ${missing[*]} (apt-get)" >&2
    "${as_root[@]}" apt-get update -qq
    DEBIAN_FRONTEND=noninteractive "${as_root[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi
