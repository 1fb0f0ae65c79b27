#!/usr/bin/env bash
# Replaces the vendored uPlot (server/ui/vendor/uplot/) with another version from the npm
# registry: ./scripts/update-uplot.sh 1.6.32. The build never fetches it: the files are kept in
# the repository. Check the page after an update (ctest -L browser) and commit the three files
# with the new version in VERSION.
set -euo pipefail
cd "$(dirname "$0")/.."
version=${1:?usage: scripts/update-uplot.sh VERSION (e.g. 1.6.32)}
dest=server/ui/vendor/uplot
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
(cd "$tmp" && npm pack --silent "uplot@$version" >/dev/null && tar xzf "uplot-$version.tgz")
cp "$tmp/package/dist/uPlot.iife.min.js" "$tmp/package/dist/uPlot.min.css" \
   "$tmp/package/LICENSE" "$dest/"
integrity=$(cd "$tmp" && npm view "uplot@$version" dist.integrity)
printf 'uplot %s\nnpm integrity %s\n' "$version" "$integrity" > "$dest/VERSION"
echo "update-uplot: $dest now holds uPlot $version"
