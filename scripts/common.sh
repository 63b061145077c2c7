# Shared set-up for the project's scripts: installs missing Debian packages and builds.
# Sourced by scripts/demo.sh and scripts/test.sh.
set -euo pipefail

GB_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# Open MPI refuses to start as root unless told otherwise (CI runs as root).
export OMPI_ALLOW_RUN_AS_ROOT=1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1

GB_PACKAGES=(g++ make cmake ccache pkg-config zlib1g-dev
  libdeal.ii-dev petsc-dev libopenmpi-dev openmpi-bin
  libvtk9-dev libeigen3-dev libgtest-dev libgmsh-dev python3 python3-matplotlib)

# The fuzz stage of scripts/test.sh: clang with libFuzzer and the sanitizer runtimes.
GB_FUZZ_PACKAGES=(clang libclang-rt-14-dev)

# gb_install_missing [package...]: installs those of the packages (default GB_PACKAGES) that
# are missing.
gb_install_missing() {
  local missing=()
  local wanted=("$@")
  [ ${#wanted[@]} -eq 0 ] && wanted=("${GB_PACKAGES[@]}")
  for p in "${wanted[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "== installing: ${missing[*]}"
    local sudo=""
    [ "$(id -u)" -ne 0 ] && sudo=sudo
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
}

# gb_build BUILD_DIR [cmake options...]: configures once, then builds incrementally.
gb_build() {
  local dir=$1
  shift
  if [ ! -f "$dir/CMakeCache.txt" ]; then
    cmake -S "$GB_ROOT" -B "$dir" -DCMAKE_BUILD_TYPE=Release "$@"
  fi
  cmake --build "$dir" -j "$(nproc)"
}
