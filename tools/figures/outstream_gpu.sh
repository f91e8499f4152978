#!/bin/bash
# On the device machine: batch throughput before (out/main: main's tree) vs after (this
# tree), interleaved rounds of tools/figures/batch_scaling.py --device gpu, one config per
# argument. out/ holds the py3.12 wheels (out/whl), the Vulkan loader debs (out/gl) and
# main's tree (BENCHMARKS.md, "The output pipeline", says how it is made).
set -u
for f in out/gl/*.deb; do dpkg -x $f /; done; ldconfig
mkdir -p /tmp/site; for w in out/whl/*.whl; do python3 -m zipfile -e $w /tmp/site >/dev/null; done
export VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
[ -f $VK_DRIVER_FILES ] || export VK_DRIVER_FILES=/usr/share/vulkan/icd.d/nvidia_icd.json
nvidia-smi --query-gpu=name --format=csv,noheader; lscpu | grep 'Model name'; nproc
here=$(pwd)
for i in $(seq 1 "${ROUNDS:-3}"); do
  for side in main stream; do
    if [ $side = main ]; then root=$here/out/main; else root=$here; fi
    for cfg in "$@"; do
      echo "== $i $side $cfg"
      (cd /tmp && PYTHONPATH=$root:/tmp/site VKPARALLAX_SPIRV_DIR=$root/spirv timeout 200 python3 $here/tools/figures/batch_scaling.py --device gpu $cfg --rounds 1 --formats png 2>&1 | grep -E '^round|Error|error' | head -5)
    done
  done
done
