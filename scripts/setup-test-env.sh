#!/usr/bin/env bash
# Set up what the test suite needs beyond `pip install -e ".[test]"`: Debian's Chromium for the
# browser test (tests/test_report_browser.py).
#
# Installs the Debian packages chromium and chromium-driver with apt-get when /usr/bin/chromium
# is missing and this runs as root with apt-get available. Otherwise it says why it skips.
# Always exits 0: without Chromium the browser test skips and says why; the rest of the suite
# runs either way. (SETUP_TEST_ENV_CHROMIUM names another binary to look for; for its own test.)
set -u

chromium="${SETUP_TEST_ENV_CHROMIUM:-/usr/bin/chromium}"
say() { printf 'setup-test-env: %s\n' "$*"; }

if [ -x "$chromium" ]; then
    say "chromium is installed ($chromium); nothing to do"
    exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
    say "skipped: $chromium is missing and installing it needs root" \
        "(run: sudo $0, or apt-get install chromium chromium-driver); the browser test will skip"
    exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
    say "skipped: $chromium is missing and there is no apt-get (not Debian/Ubuntu);" \
        "install Chromium by other means, or the browser test will skip"
    exit 0
fi

export DEBIAN_FRONTEND=noninteractive
say "installing Debian's chromium and chromium-driver with apt-get"
if ! log="$(apt-get -qq update 2>&1)"; then
    say "skipped: apt-get update failed (the browser test will skip):"
    printf '%s\n' "$log" | tail -n 3
    exit 0
fi
if ! log="$(apt-get -qq install -y chromium chromium-driver 2>&1)"; then
    say "skipped: apt-get install chromium chromium-driver failed (the browser test will skip):"
    printf '%s\n' "$log" | tail -n 3
    exit 0
fi
if [ -x "$chromium" ]; then
    say "installed $("$chromium" --version 2>/dev/null || echo chromium)"
else
    say "apt-get finished but $chromium is still missing; the browser test will skip"
fi
exit 0
