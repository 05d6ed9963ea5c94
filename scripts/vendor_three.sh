#!/usr/bin/env bash
# Vendor three.js for the 3D viewer (service/static/mesh.html): the pinned npm package's ES modules that the
# viewer imports, with its licence, under service/static/vendor/three (served by the service itself: no CDN).
#   bash scripts/vendor_three.sh            # the pinned version below
set -euo pipefail
VERSION="0.187.0"
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
DEST="$ROOT/service/static/vendor/three"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
(cd "$TMP" && npm pack --silent "three@$VERSION" >/dev/null && tar xzf "three-$VERSION.tgz")
PKG="$TMP/package"
rm -rf "$DEST"
mkdir -p "$DEST/build" "$DEST/examples/jsm/controls" "$DEST/examples/jsm/loaders" "$DEST/examples/jsm/utils"
cp "$PKG/LICENSE" "$DEST/LICENSE"
cp "$PKG/build/three.module.js" "$PKG/build/three.core.js" "$DEST/build/"
cp "$PKG/examples/jsm/controls/OrbitControls.js" "$DEST/examples/jsm/controls/"
cp "$PKG/examples/jsm/loaders/GLTFLoader.js" "$DEST/examples/jsm/loaders/"
cp "$PKG/examples/jsm/utils/BufferGeometryUtils.js" "$PKG/examples/jsm/utils/SkeletonUtils.js" "$DEST/examples/jsm/utils/"
INTEGRITY="$(cd "$TMP" && npm view "three@$VERSION" dist.integrity)"
cat > "$DEST/README.md" <<TXT
# three.js $VERSION (vendored)

The npm package \`three@$VERSION\` (MIT licence: \`LICENSE\`), integrity \`$INTEGRITY\`: the ES modules the 3D
viewer imports (\`build/three.module.js\` with \`build/three.core.js\`; from \`examples/jsm\`: OrbitControls,
GLTFLoader and the two utilities it imports), unchanged. Written by \`scripts/vendor_three.sh\` (edit its
VERSION to update); served under \`/static/vendor/three/\` so that the viewer needs no network.
TXT
echo "vendored three@$VERSION into $DEST"
