#!/usr/bin/env bash
# Idempotent set-up of the project-local virtualenv `.venv` with the pinned stack.
#
#   bash tools/install.sh          # creates/updates .venv, prints each step
#
# A second run with unchanged requirements finishes in about a second (stamp file);
# after a change of requirements it reuses pip's wheel cache (the compiled mmcv wheel
# included), so it takes a couple of minutes, not the ~6 minute mmcv compile.
# GPU users: replace `spconv` by the `spconv-cuXXX` package that matches their CUDA and run
# this on the CUDA machine; mmcv then compiles its CUDA ops too (torch sees CUDA).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
VENV=${CTRL_VENV:-$ROOT/.venv}
PY=${PYTHON:-python3.11}
STAMP=$VENV/.ctrl_install_stamp

say() { printf '[install] %s\n' "$*"; }

want=$(cat tools/install.sh requirements/*.txt setup.py | sha256sum | cut -d' ' -f1)
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ] \
   && "$VENV/bin/python" -c "import ctrl_plugin" >/dev/null 2>&1; then
  say "environment up to date ($VENV)"
  exit 0
fi

if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
  say "installing system library libusb-1.0-0 (needed by open3d)"
  if [ "$(id -u)" = 0 ]; then
    (apt-get update -qq && apt-get install -y -qq libusb-1.0-0) >/dev/null
  else
    sudo apt-get update -qq && sudo apt-get install -y -qq libusb-1.0-0 >/dev/null
  fi
fi

if [ ! -x "$VENV/bin/python" ]; then
  say "creating virtualenv $VENV with $PY"
  "$PY" -m venv "$VENV"
fi
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check)
# pip, without the machine-specific "Location ... is ignored" notes of local index mirrors;
# keeps pip's exit status.
pip_install() {
  "${PIP[@]}" install "$@" 2>&1 | { grep -v 'is ignored: it is neither a file nor a directory' || true; }
  return "${PIPESTATUS[0]}"
}

say "build tools + torch 2.13.0 (CPU build from the local wheel where present)"
pip_install -q "setuptools==80.9.0" wheel ninja "numpy==1.26.4" "torch==2.13.0"

if ! "$VENV/bin/python" -c "import mmcv, mmcv.ops; assert mmcv.__version__ == '2.1.0'" >/dev/null 2>&1; then
  say "mmcv 2.1.0 with compiled ops (first time ~6 min on 2 cores; then pip's wheel cache)"
  MMCV_WITH_OPS=1 FORCE_CUDA=${FORCE_CUDA:-0} MAX_JOBS=${MAX_JOBS:-2} \
    CFLAGS="-DNDEBUG -O3 -g0" CXXFLAGS="-DNDEBUG -O3 -g0" \
    pip_install -q --no-build-isolation "mmcv==2.1.0"
fi

say "runtime requirements"
pip_install -q -r requirements/runtime.txt -r requirements/tests.txt
say "mmdet3d 1.4.0 (--no-deps, runtime deps above)"
pip_install -q --no-deps "mmdet3d==1.4.0"
say "ctrl_plugin (editable)"
pip_install -q --no-deps --no-build-isolation -e .

"$VENV/bin/python" - <<'PY'
import torch, mmcv, mmengine, mmdet, mmdet3d, spconv, open3d, filterpy
print('[install] torch', torch.__version__, '| mmcv', mmcv.__version__, '| mmengine',
      mmengine.__version__, '| mmdet', mmdet.__version__, '| mmdet3d', mmdet3d.__version__,
      '| open3d', open3d.__version__)
PY
echo "$want" > "$STAMP"
say "done"
