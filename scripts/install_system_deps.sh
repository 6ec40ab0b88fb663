#!/usr/bin/env bash
# System libraries the Python packages cannot bring: Debian's libtbb12 for ecospy (ecos).
# Installs with apt-get when run as root; otherwise says what is missing (those tests skip).
set -u
if ldconfig -p 2>/dev/null | grep -q 'libtbb\.so\.12'; then
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing libtbb12 (needed by ecospy) with apt-get"
  apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libtbb12 >/dev/null \
    && exit 0
  echo "warning: apt-get could not install libtbb12: the ecos tests will be skipped" >&2
else
  echo "warning: libtbb12 is missing and cannot be installed here (not root / no apt-get):" \
       "the ecos tests will be skipped" >&2
fi
exit 0
