#!/usr/bin/env bash
# Create bench/peers/.venv and install the pinned peer engines.
# Usage: bench/peers/setup.sh            (uses $PYTHON, default python3)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
PY="${PYTHON:-python3}"

ver="$("$PY" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
case "$ver" in
  3.10|3.11|3.12) ;;
  *) echo "warning: $PY is Python $ver; taichi 1.7.4 needs 3.8-3.12 (set PYTHON=python3.11)" >&2 ;;
esac

if [ ! -x "$venv/bin/python" ]; then
  if ! "$PY" -c 'import venv, ensurepip' >/dev/null 2>&1; then
    if command -v apt-get >/dev/null 2>&1; then
      if ! apt-get install -y "python${ver}-venv" python3-venv >/dev/null 2>&1; then
        apt-get update
        apt-get install -y python3-venv || apt-get install -y "python${ver}-venv"
      fi
    else
      echo "error: $PY has no venv/ensurepip and apt-get is missing" >&2
      exit 1
    fi
  fi
  "$PY" -m venv "$venv"
fi

"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet -r "$here/requirements.txt"
"$venv/bin/python" - <<'PY'
import importlib
for m in ("numpy", "warp", "newton", "taichi", "mujoco", "pybullet", "rapier3d"):
    try:
        importlib.import_module(m)
        print(f"ok   {m}")
    except Exception as e:  # noqa: BLE001
        print(f"FAIL {m}: {e!r}")
PY
echo "peer venv ready: $venv"
