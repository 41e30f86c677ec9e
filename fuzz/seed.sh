#!/usr/bin/env bash
# Seeds the fuzz corpora: the built-in presets, and the payloads of small checkpoints of both
# models in every dimension, so that fuzzing starts from inputs that are read whole.
# Run from fuzz/ after `cargo build --release` in the repository root.
set -euo pipefail
clump=../target/release/clump
mkdir -p corpus/preset corpus/checkpoint
cp ../assets/presets/*.toml corpus/preset/
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for model in ggm bam; do
  for dim in 1 2 3; do
    out=$work/$model-$dim
    "$clump" run --model "$model" --dim "$dim" --n 40 --phi 0.2 --t-end 5 \
      --checkpoint-every 0 --out "$out" > /dev/null
    # The header: magic (8), format (4), version length (4), version, length (8), checksum (4).
    version=$(grep -m1 '^version' ../Cargo.toml | cut -d'"' -f2)
    tail -c +$((8 + 4 + 4 + ${#version} + 8 + 4 + 1)) "$out/checkpoint.bin" \
      > "corpus/checkpoint/$model-$dim"
  done
done
ls corpus/preset corpus/checkpoint | wc -l
