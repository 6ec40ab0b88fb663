#!/usr/bin/env bash
# System packages the Python packages cannot bring, for `make test` only (never `make run`):
#   libtbb12            ecospy (the ecos tests)
#   wine64              runs the win64 / x86_64-windows FMU binaries (its program: /usr/lib/wine/wine64)
#   qemu-user           runs the aarch64-linux FMU binaries (qemu-aarch64)
#   libc6-arm64-cross   the aarch64 glibc sysroot qemu-aarch64 -L takes (/usr/aarch64-linux-gnu)
#   chromium, chromium-driver   the viewer's tests in a real browser, headless (no browser download)
# Installs what is missing with apt-get when run as root, and exits non-zero when it cannot (the
# tests need them: tests/expected_skips.toml allows their skips only where apt-get cannot run).
# Not root or no apt-get: says what is missing and exits 0 (those skips are then declared ones).
set -u
missing=()
ldconfig -p 2>/dev/null | grep -q 'libtbb\.so\.12' || missing+=(libtbb12)
[ -x /usr/lib/wine/wine64 ] || command -v wine64 >/dev/null 2>&1 || missing+=(wine64)
command -v qemu-aarch64 >/dev/null 2>&1 || missing+=(qemu-user)
[ -d /usr/aarch64-linux-gnu/lib ] || missing+=(libc6-arm64-cross)
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
command -v chromedriver >/dev/null 2>&1 || missing+=(chromium-driver)
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing ${missing[*]} with apt-get (ecos; the Windows and aarch64 FMU binaries under wine and qemu; the viewer in Chromium)"
  apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive \
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null && exit 0
  echo "error: apt-get could not install ${missing[*]}, which the tests need" >&2
  exit 1
else
  echo "warning: ${missing[*]} missing and cannot be installed here (not root / no apt-get):" \
       "the tests that need them will be skipped" >&2
fi
exit 0
