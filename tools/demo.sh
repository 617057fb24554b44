#!/usr/bin/env bash
# Installs what is missing, builds nuc, and runs the main job on the built-in default
# surface (the middle saddle), writing the results to ./out.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DNUC_BUILD_TESTS=OFF >/dev/null
cmake --build build -j"$(nproc)" --target nuc_cli
./build/nuc demo -o out
