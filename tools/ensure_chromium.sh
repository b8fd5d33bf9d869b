#!/bin/sh
# Install headless Chromium and its WebDriver (Debian packages) when they are missing.
# Used by the report test (tests/report/test_report_browser.py); run as root, or with
# sudo available. Does nothing when /usr/bin/chromium and /usr/bin/chromedriver exist.
set -eu
if [ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ]; then
    exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
        echo "ensure_chromium: not root and no sudo; install chromium chromium-driver" >&2
        exit 1
    fi
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq chromium chromium-driver
