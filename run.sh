#!/usr/bin/env bash
# fjr's two commands: `bash run.sh study` (set up, then the DLCC study over ROS 2) and
# `bash run.sh test` (set up, then lint and the whole test suite). Extra arguments go to the job.
# Also: `bash run.sh node <executable> …` (ros2 run fjr <executable>), `bash run.sh hardware …`
# (the DLCC supervisor on a real arm) and `bash run.sh hardware-demo` (against the emulated arm).
set -euo pipefail
cd "$(dirname "$0")"
top=$(pwd)

# DDS stays on this host; nothing here may send discovery traffic off it.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export MPLBACKEND=Agg
export PYTHONDONTWRITEBYTECODE=1

venv="$top/.venv"
py_cmd=$(command -v python3.11 || command -v python3 || true)
if [ -z "$py_cmd" ]; then
  echo "run.sh: Python 3.11 is required (Debian 12: apt-get install python3)" >&2
  exit 1
fi
if ! "$py_cmd" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
  echo "run.sh: Python 3.11 is required, found $("$py_cmd" --version) at $py_cmd" >&2
  exit 1
fi

if [ ! -x "$venv/bin/python" ]; then
  if ! "$py_cmd" -m venv "$venv" 2>/dev/null; then
    rm -rf "$venv"
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
      echo "run.sh: installing python3-venv (Debian's venv module)"
      apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null
      "$py_cmd" -m venv "$venv"
    else
      echo "run.sh: '$py_cmd -m venv' failed; on Debian: sudo apt-get install python3-venv" >&2
      exit 1
    fi
  fi
fi

# The trial engine compiles its functions with gcc; without one they run, slower, in CasADi's
# virtual machine (same results).
if ! command -v gcc >/dev/null && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "run.sh: installing gcc (Debian's C compiler, for the compiled trial engine)"
  apt-get update -qq && apt-get install -y -qq gcc >/dev/null || echo "run.sh: no gcc; trials run uncompiled" >&2
fi

stamp="$venv/.requirements.sha256"
want=$(sha256sum requirements.txt | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "run.sh: installing the pinned environment into .venv (one time)"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -r requirements.txt
  echo "$want" > "$stamp"
fi
export PATH="$venv/bin:$PATH"

# tf2_msgs (BSD, vendored from ros2/geometry2 0.36.4): the wheels have no /tf message package,
# so it is built from its definitions into .venv (one time, about a minute; vendor/README.md).
# Rebuilt when the pinned environment, the definitions or the build script change.
for tool in cmake g++; do
  if ! command -v "$tool" >/dev/null && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "run.sh: installing $tool (Debian's package, to build tf2_msgs)"
    apt-get update -qq && apt-get install -y -qq "$tool" >/dev/null
  fi
done
tf_stamp="$venv/.tf2_msgs.sha256"
tf_want=$({ cat requirements.txt tools/build_tf2_msgs.py
            find vendor/tf2_msgs -type f | LC_ALL=C sort | xargs cat; } | sha256sum | cut -d' ' -f1)
if [ "$(cat "$tf_stamp" 2>/dev/null)" != "$tf_want" ]; then
  echo "run.sh: building tf2_msgs into .venv (one time)"
  "$venv/bin/python" tools/build_tf2_msgs.py
  echo "$tf_want" > "$tf_stamp"
fi

workspace() {
  # Build the package the way a ROS 2 workspace does, so `ros2 run fjr ...` resolution works.
  colcon --log-base log build --base-paths . --build-base build --install-base install \
    --symlink-install --event-handlers console_direct- >/dev/null
  set +u
  # shellcheck disable=SC1091
  source install/setup.bash  # AMENT_PREFIX_PATH and PYTHONPATH of the built package
  set -u
  export AMENT_PREFIX_PATH="$AMENT_PREFIX_PATH:$venv"  # the ROS wheels' own ament index
}

job="${1:-}"
[ $# -gt 0 ] && shift
case "$job" in
  study)
    workspace
    exec python -m fjr_dlcc.launch_study "$@"
    ;;
  test)
    ruff check .
    if [ $# -eq 0 ]; then
      # The whole suite on up to 2 workers (pytest-xdist), a module per worker: its ROS tests
      # wait on nodes and DDS as much as they compute. Given arguments, pytest runs as told.
      exec python -m pytest -n auto --maxprocesses 2 --dist loadscope
    fi
    exec python -m pytest "$@"
    ;;
  node)  # `bash run.sh node <executable> [--ros-args ...]`: what `ros2 run fjr ...` does
    workspace
    exe="${1:-}"
    [ $# -gt 0 ] && shift
    if [ ! -x "install/fjr/lib/fjr/$exe" ]; then
      echo "run.sh node: no executable '$exe'; one of: $(ls install/fjr/lib/fjr | tr '\n' ' ')" >&2
      exit 2
    fi
    exec "install/fjr/lib/fjr/$exe" "$@"
    ;;
  hardware)  # `bash run.sh hardware [options]`: python -m fjr_dlcc.launch_hardware
    workspace
    exec python -m fjr_dlcc.launch_hardware "$@"
    ;;
  hardware-demo)  # the hardware flow against fjr's emulated arm, the guided search included
    workspace
    exec python -m fjr_dlcc.launch_hardware --config config/paper.yaml \
      --config config/paper_rest_to_rest.yaml --config config/hardware_demo.yaml --emulated \
      --rest-pose 0.10,1.42 --search \
      --out results/hardware_demo --bags bags/hardware_demo "$@"
    ;;
  *)
    echo "usage: bash run.sh study [options] | bash run.sh test [pytest options]" \
         "| bash run.sh node <executable> [--ros-args …] | bash run.sh hardware [options]" \
         "| bash run.sh hardware-demo [options]" >&2
    exit 2
    ;;
esac
