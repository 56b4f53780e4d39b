#!/usr/bin/env bash
# vh: the one entry point of the project. Run `./vh help` for the commands.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
BUILD=${VH_BUILD_DIR:-$ROOT/build}
JOBS=${VH_JOBS:-$(nproc)}

# Every Debian 12 package the project needs, and what for (see README "Dependencies").
PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libfastrtps-dev fastddsgen fastdds-tools       # DDS bus, IDL code generation, discovery server
  cyclonedds-dev cyclonedds-tools                # interop tests: a Cyclone DDS reader (C API, idlc)
  libeigen3-dev                                  # dynamics, controller
  libbullet-dev libbullet-extras-dev             # physics (double-precision libraries)
  liburdfdom-dev liburdfdom-tools                # URDF parsing, check_urdf
  libyaml-cpp-dev libcli11-dev libspdlog-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev     # tests and benchmarks
  libmujoco-dev libqhull-dev                     # comparison peer in benchmarks
  can-utils user-mode-linux kmod                 # SocketCAN tools; vcan test harness kernel
  iproute2 procps                                # network namespaces in tests, process tools
  openssl libssl-dev                             # DDS-Security material (./vh security), its checks
  python3 python3-matplotlib python3-yaml        # demo plots
  clang libclang-rt-14-dev                       # libFuzzer targets
  libboost-dev nodejs chromium-headless-shell    # viewer: Boost.Beast; its page's tests (Node, headless Chromium)
)
# npm: Debian's, unless one is there already (NodeSource's nodejs bundles its own npm).
command -v npm >/dev/null || PACKAGES+=(npm)

log() { printf '\033[1;34mvh:\033[0m %s\n' "$*" >&2; }
die() { printf '\033[1;31mvh: error:\033[0m %s\n' "$*" >&2; exit 2; }

usage() {
  cat <<USAGE
usage: ./vh COMMAND [ARGS]

  setup             install the Debian packages the project needs (needs root; idempotent)
  build             configure and build into build/ (binaries in build/bin/)
  test [CTEST...]   setup + build, then run the whole test suite through ctest
  demo [ARGS...]    setup + build, then run the demo (./vh demo --help for its options)
  bench [NAME...]   run benchmarks: dds, dynamics, physics, controller, mocap, haptics, viewer,
                    cosim, locomotion (all when no name); extra args after -- go to each benchmark,
                    e.g. ./vh bench dds -- --json out/dds.json; by name only (minutes of real
                    time): realtime (the dwarf services with --realtime, clip looped, 10 min:
                    deadline misses, overruns, skipped states, mocap-sample-to-torque latency,
                    controller compute time; -- --minutes N) and soak (./vh soak)
  launch CONFIG     start the services listed in a launch YAML (see deploy/launch/)
  security init [--dir D] [--days N] | check   DDS-Security material for --qos-set secure
  soak [--minutes N] [--qos-set SET] [--realtime]  the dwarf services in real time, clip looped: RSS,
                    deadline misses, overruns (tests/faults/README.md)
  help              this text

Environment: VH_BUILD_DIR (default build/), VH_JOBS (default nproc),
             VH_CMAKE_ARGS (extra cmake arguments, e.g. -DVH_WITH_HAPTICS=OFF).
USAGE
}

missing_packages() {
  local p
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'ok installed' || echo "$p"
  done
}

cmd_setup() {
  command -v dpkg-query >/dev/null || die "setup needs a Debian system (dpkg-query not found)"
  local missing
  missing=$(missing_packages | tr '\n' ' ')
  [ -z "${missing// /}" ] && { setup_npm; return 0; }
  if [ "$(id -u)" -ne 0 ]; then
    die "missing Debian packages: $missing
  run ./vh setup as root (or: sudo apt-get install $missing)"
  fi
  log "installing: $missing"
  export DEBIAN_FRONTEND=noninteractive
  # A fresh machine has empty apt lists: update first, quietly.
  apt-get -o DPkg::Lock::Timeout=600 update -qq >/dev/null
  # shellcheck disable=SC2086
  apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends $missing >/dev/null \
    || die "apt-get install failed for: $missing"
  missing=$(missing_packages | tr '\n' ' ')
  [ -z "${missing// /}" ] || die "still missing after install: $missing"
  setup_npm
}

# The viewer's npm packages (three.js; puppeteer-core, @mcap/core... for its tests), from the
# committed lockfile, whenever node_modules is missing or older than the lockfile.
setup_npm() {
  local d="$ROOT/viewer"
  [ -f "$d/package-lock.json" ] || return 0
  [ -f "$d/node_modules/.package-lock.json" ] && [ ! "$d/package-lock.json" -nt "$d/node_modules/.package-lock.json" ] && return 0
  command -v npm >/dev/null || die "npm not found (install Debian's npm: ./vh setup as root)"
  log "npm ci in viewer/ (from package-lock.json)"
  (cd "$d" && npm ci --no-audit --no-fund --loglevel=error >/dev/null) || die "npm ci failed in viewer/"
}

cmd_build() {  # [TARGET...]: default all
  local gen=() targets=()
  [ $# -gt 0 ] && targets=(--target "$@")
  command -v ninja >/dev/null && gen=(-G Ninja)
  if [ ! -f "$BUILD/CMakeCache.txt" ]; then
    # shellcheck disable=SC2086
    cmake -S "$ROOT" -B "$BUILD" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release ${VH_CMAKE_ARGS:-} >/dev/null
  fi
  cmake --build "$BUILD" --parallel "$JOBS" "${targets[@]}"
}

cmd_test() {
  cmd_setup
  cmd_build
  cd "$BUILD"
  ctest --output-on-failure --parallel "$JOBS" --timeout 900 "$@"
}

cmd_demo() {
  cmd_setup
  cmd_build vh_demo_programs  # only what the demo runs, not the tests
  # --qos-set secure*: DDS-Security material in $VH_SECURITY_DIR (default out/security)
  if [[ " $* " == *" --qos-set secure"* || " $* " == *" --qos-set=secure"* ]] &&
     [ ! -f "${VH_SECURITY_DIR:-$ROOT/out/security}/identity_ca.pem" ]; then
    /usr/bin/python3 "$ROOT/deploy/security/vh_security.py" init --dir "${VH_SECURITY_DIR:-$ROOT/out/security}"
  fi
  exec /usr/bin/python3 "$ROOT/deploy/demo/demo.py" --root "$ROOT" --bin "$BUILD/bin" "$@"
}

cmd_bench() {
  local names=() extra=() all=(dds dynamics physics controller mocap haptics cosim viewer locomotion) n seen_dashes=0
  for a in "$@"; do
    if [ $seen_dashes -eq 1 ]; then extra+=("$a");
    elif [ "$a" = "--" ]; then seen_dashes=1;
    elif [[ "$a" == -* ]]; then extra+=("$a"); seen_dashes=1;
    else names+=("$a"); fi
  done
  [ ${#names[@]} -eq 0 ] && names=("${all[@]}")
  cmd_setup
  cmd_build
  local rc=0
  for n in "${names[@]}"; do
    # Minutes of real time each, so never part of "all": ./vh bench realtime, ./vh bench soak.
    if [ "$n" = realtime ] || [ "$n" = soak ]; then
      cmd_build vh_demo_programs vh-fault-watch vh-machine-probe >/dev/null
      log "benchmark $n"
      if [ "$n" = realtime ]; then
        /usr/bin/python3 "$ROOT/tests/faults/soak.py" --bin "$BUILD/bin" --root "$ROOT" --realtime --minutes 10 \
          --title "bench realtime" "${extra[@]}" || rc=$?
      else
        /usr/bin/python3 "$ROOT/tests/faults/soak.py" --bin "$BUILD/bin" --root "$ROOT" "${extra[@]}" || rc=$?
      fi
      continue
    fi
    local exe="$BUILD/bin/vh-bench-$n"
    [[ " ${all[*]} " == *" $n "* ]] || die "unknown benchmark '$n' (known: ${all[*]}; by name only: realtime soak)"
    [ -x "$exe" ] || { log "benchmark $n is not built ($exe missing)"; rc=1; continue; }
    log "benchmark $n"
    "$exe" "${extra[@]}" || rc=$?
  done
  return $rc
}

cmd_launch() {
  [ $# -ge 1 ] || die "usage: ./vh launch CONFIG.yaml"
  [ -x "$BUILD/bin/vh-launch" ] || cmd_build
  exec "$BUILD/bin/vh-launch" "$@"
}

[ $# -ge 1 ] || { usage; exit 2; }
c=$1; shift
case "$c" in
  setup) cmd_setup "$@" ;;
  build) cmd_build "$@" ;;
  test) cmd_test "$@" ;;
  demo) cmd_demo "$@" ;;
  bench) cmd_bench "$@" ;;
  launch) cmd_launch "$@" ;;
  soak) cmd_build vh_demo_programs vh-fault-watch vh-machine-probe; exec /usr/bin/python3 "$ROOT/tests/faults/soak.py" --bin "$BUILD/bin" --root "$ROOT" "$@" ;;
  security) exec /usr/bin/python3 "$ROOT/deploy/security/vh_security.py" "$@" ;;
  help|-h|--help) usage ;;
  *) usage; die "unknown command '$c'" ;;
esac
