#!/usr/bin/env bash
# OMSimulator (OpenModelica's FMI/SSP engine) for the cross-tool runs: unpacked into .tools/ from
# the prebuilt archive beside the project (../shared/tools/omsimulator/) when there is one.
# Elsewhere `pip install omsimulator` (needs internet) or OMSIMULATOR_HOME=<its folder>;
# Without an archive the OMSimulator tests skip (a declared skip); an archive that does not
# unpack is an error (exit 1): where the archive is, those tests must run.
set -u
here=$(cd "$(dirname "$0")/.." && pwd)
archive="$here/../shared/tools/omsimulator/omsimulator-linux-x86_64.tar.xz"
if [ -d "$here/.tools/omsimulator" ]; then
  exit 0
fi
if [ -f "$archive" ]; then
  if ! { mkdir -p "$here/.tools" && tar xJf "$archive" -C "$here/.tools"; }; then
    echo "error: could not unpack $archive into .tools/" >&2
    rm -rf "$here/.tools/omsimulator"
    exit 1
  fi
  echo "unpacked OMSimulator into .tools/"
else
  echo "note: no OMSimulator archive at $archive: the OMSimulator tests will be skipped" >&2
fi
exit 0
