#!/usr/bin/env bash
# open3d needs libusb-1.0 at import time. Install it where we can (root on Debian/Ubuntu),
# otherwise say exactly what is missing.
set -euo pipefail
if ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing system library libusb-1.0-0 (needed by open3d)" >&2
  apt-get update -qq >/dev/null
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null
  exit 0
fi
echo "error: the system library libusb-1.0 is missing (open3d needs it);" \
     "install it, e.g. 'sudo apt-get install libusb-1.0-0', then rerun 'make setup'" >&2
exit 1
