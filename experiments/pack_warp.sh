#!/usr/bin/env bash
# Packs warp-lang (MJX's Warp kernels) for the device machine, which has no warp-lang and
# takes at most 64 MiB a call: the package without its CPU compiler (warp-clang.so) and
# examples, xz-compressed and split into parts under .wparts/N/ (git-ignored), one folder
# per `run` call:
#   bash experiments/pack_warp.sh   # -> .wparts/0/{part-00,SHA256,COUNT}, .wparts/1/part-01
# The first part is small enough to travel with .whl. Call k carries .wparts/k (the first
# with .whl, the second alone); experiments/device_bench.sh gathers the
# parts in /tmp/wparts on the (still warm) machine and installs warp once all have come.
set -euo pipefail
version=${WARP_VERSION:-1.18.0}
work=$(mktemp -d)
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
  --implementation cp --platform manylinux_2_28_x86_64 -d "$work" "warp-lang==$version"
(cd "$work" && unzip -q warp_lang-*.whl 'warp/*' -x 'warp/examples/*' 'warp/tests/*' \
  'warp/bin/warp-clang.so' && tar cf - warp | xz -9 -T0 > warp.tar.xz)
rm -rf .wparts && mkdir -p .wparts
mkdir -p .wparts/0 .wparts/1
head -c 35000000 "$work/warp.tar.xz" > .wparts/0/part-00
tail -c +35000001 "$work/warp.tar.xz" > .wparts/1/part-01
(cd "$work" && sha256sum warp.tar.xz | cut -d' ' -f1) > .wparts/0/SHA256
echo 2 > .wparts/0/COUNT
rm -rf "$work"
ls -l .wparts/*
