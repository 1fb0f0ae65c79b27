#!/bin/sh
# Prints, one a line, the Debian packages that own the shared libraries BINARY loads (from ldd
# and dpkg -S), so the runtime image installs exactly those and no build tools. Run in the
# build stage of docker/Dockerfile; fails when a library belongs to no package.
#   runtime-packages.sh BINARY
set -eu
binary="$1"
libs="$(ldd "$binary" | awk '/=> \// { print $3 }')"
[ -n "$libs" ] || { echo "runtime-packages: ldd found no libraries for $binary" >&2; exit 1; }
for lib in $libs; do
  real="$(readlink -f "$lib")"
  # With the merged /usr, dpkg knows a file under one of its two names.
  owner="$(dpkg -S "$real" 2>/dev/null || dpkg -S "${real#/usr}" 2>/dev/null ||
           dpkg -S "/usr$real" 2>/dev/null || dpkg -S "$lib" 2>/dev/null)" || {
    echo "runtime-packages: no package owns $lib ($real)" >&2
    exit 1
  }
  echo "${owner%%:*}"
done | sort -u
