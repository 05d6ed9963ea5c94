#!/usr/bin/env bash
# Build the local base image of the Dockerfile (no registry needed): a minimal Debian bookworm root
# filesystem made by debootstrap, with Python 3.11, venv, the CA certificates and libgomp (the OpenMP
# threading layer of the solver's kernels), imported into Docker as `caging-base:bookworm`.
#
#   scripts/build_base_image.sh [IMAGE]        # IMAGE defaults to caging-base:bookworm
#
# Debian's default mirror is used unless DEBIAN_MIRROR is set. About 3 minutes; run as root.
set -euo pipefail

IMAGE=${1:-caging-base:bookworm}
SUITE=${SUITE:-bookworm}
DOCKER=${DOCKER:-/usr/bin/docker}
root=$(mktemp -d /tmp/caging-base.XXXXXX)
trap 'rm -rf "$root"' EXIT

# shellcheck disable=SC2086 # DEBIAN_MIRROR is one optional word
debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates,libgomp1 \
    "$SUITE" "$root" ${DEBIAN_MIRROR:-}
# What an image does not need: package lists and caches, documentation, locales other than C.
rm -rf "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/* "$root"/usr/share/doc/* "$root"/usr/share/man/* \
    "$root"/usr/share/info/* "$root"/usr/share/locale/* "$root"/var/log/*
tar --numeric-owner -C "$root" -c . | "$DOCKER" import \
    --change 'ENV LANG=C.UTF-8' \
    --change 'CMD ["/bin/bash"]' \
    --message "debootstrap --variant=minbase $SUITE + python3 python3-venv ca-certificates libgomp1" \
    - "$IMAGE"
"$DOCKER" image ls "$IMAGE"
