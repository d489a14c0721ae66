#!/usr/bin/env bash
# Run the integration tests of UR's C++ client library (written for URSim) against rtde_emu.
#
# Usage: tools/urcl-integration.sh PATH_TO_CHECKOUT [binary ...]
#   PATH_TO_CHECKOUT  a work tree of UniversalRobots/Universal_Robots_Client_Library (never committed here)
#   binary            test binaries to run (default: every robot-facing one, headless and _urcap, in the
#                     order the library's tests/CMakeLists.txt registers them, which is the order ctest runs)
#
# Modes (URCL_MODE):
#   ci (default)  UR's CI way: ONE emulator for the whole run, started once like URSim in the library's
#                 .github/workflows/ci.yml (scripts/start_ursim.sh, then "ctest"), and every test case of
#                 every binary in its own process, in ctest's order (gtest_add_tests registers each case
#                 as its own ctest test). The robot's state carries over from one test case to the next.
#   per-test      one emulator per binary, each test case of the binary in its own process
#   binary        one emulator per binary, the whole binary in one process
#   (several cases stop the client library's own primary pipeline for good, e.g.
#   send_robot_program_retry_on_failure, so one process cannot run a whole binary reliably)
#
# Environment:
#   URCL_ROW      a row of UR's CI matrix, named as CI names its jobs: VERSION-MODEL, e.g. 5.9.4-ur5e or
#                 latest-ur20 (job run_tests: the whole suite, ROBOT_MODEL not given to the tests), or
#                 5.9.4-ur3e, 5.25.1-ur20 ... (job robot_model_check: only PrimaryClientTest.test_robot_type,
#                 with ROBOT_MODEL). Sets URCL_MODEL, URSIM_VERSION and the programs folder. Every
#                 generation: CB3 (3.x, programs/cb3), e-series (5.x) and PolyScope X (10.x: no dashboard,
#                 the Robot API on port 80). `URCL_ROW=list` prints the matrix; `URCL_ROW=all` runs the seven
#                 run_tests rows one after the other (each with its own emulator) and prints one table;
#                 several rows separated by spaces run the same way.
#   URCL_MODEL    robot model as start_ursim.sh -m takes it (default: ROBOT_MODEL if set, else ur3e); given to
#                 the emulator as --robot MODEL when the emulator has that option (probed in --help); without
#                 it only ur3e (the emulator's arm) can run.
#   ROBOT_MODEL   when set, exported to the tests unchanged (PrimaryClientTest.test_robot_type compares the
#                 robot type the primary interface reports with it; it skips when ROBOT_MODEL is unset, as in
#                 UR's run_tests job).
#   URSIM_VERSION unset by default; when set it is exported to the tests, as UR's CI does (e.g. latest:
#                 RTDEClientTest.check_all_rtde_output_variables_exist runs only then), and the emulator
#                 reports that PolyScope version (--polyscope-version; latest = the newest 5.x release the
#                 emulator's RTDE catalogue knows, see LATEST_5X below) unless URCL_POLYSCOPE_VERSION or
#                 a --polyscope-version in EMU_ARGS says otherwise.
#   URCL_FILTER   gtest pattern of the test cases to run (default *; the exclusions below always apply)
#   URCL_HOST     loopback address for the emulator (default 127.0.0.171; must be free; must be 127.x.y.z)
#   URCL_TEST_TIMEOUT  seconds one test case may take (default 180); a stall counts as failed
#   URCL_TIMEOUT  seconds one binary may take in binary mode (default 600); a binary that does not finish fails
#   URCL_GTEST_SRC a googletest source tree to build the tests with (default: Debian's package); UR's
#                 CI builds with the version tests/CMakeLists.txt pins (v1.17.0 at the time of writing)
#   URCL_NETNS    1 (default): run in a network namespace of its own (loopback only; the client library's
#                 ports 50001-50004 reserved from the ephemeral range; needs root); 0: the machine's
#   URCL_EXAMPLES 1: after the tests, build and run the library's examples on the same robot, as the CI
#                 job's "run examples" step does (./run_examples.sh ROBOT_IP 1); one table row each
#   RTDE_EMU      command that starts the emulator (default: $repo/.venv/bin/rtde-emu; from a git worktree
#                 without its own .venv: the main work tree's .venv python with "-m rtde_emu" and this
#                 repository first on PYTHONPATH)
#   EMU_ARGS      extra rtde-emu options. Always given: --programs (the library's e-series test programs) and
#                 --remote-control-disabled (URSim's default setting, which the dashboard tests assume:
#                 "is in remote control" false while every command is accepted), and the bare scene
#                 (rtde_emu/models/scenes/bare.xml: URSim simulates no table, and the tests fold the arm below
#                 the base plane). A later --scene in EMU_ARGS replaces it.
#
# Builds the tests if needed (cmake, g++ and Debian's googletest sources, installed when missing: the
# library's own download of googletest cannot work offline), then runs them and prints the pass table.
# The library's ctest is never run: its tests carry a compiled-in private-range robot address.
#
# Always excluded: *connect_non_running_robot* and DashboardClientTestX.connect (each dials a
# private-range address, which must never be contacted: 192.168.56.x), and the tests of the library's own fake servers (*fake_server*,
# *destroy_client_after_server_stops_sending*, RTDEClientTest.test_initialization, PrimaryClientFakeTest.*),
# which bind the robot's ports themselves and say nothing about the robot.
set -uo pipefail

# UR's CI matrix (.github/workflows/ci.yml): VERSION-MODEL -> job and program folder
# (tests/resources/dockerursim/programs/<folder>).
ci_matrix=(
  "run_tests 3.14.3-ur5 cb3" "run_tests 5.9.4-ur5e e-series" "run_tests latest-ur20 e-series"
  "run_tests 10.7.0-ur5e polyscopex" "run_tests 10.11.0-ur5e polyscopex" "run_tests 10.12.0-ur5e polyscopex"
  "run_tests 10.13.0-ur7e polyscopex"
  "check_model 3.14.3-ur3 cb3" "check_model 3.15.8-ur5 cb3" "check_model 3.15.8-ur10 cb3"
  "check_model 5.9.4-ur3e e-series" "check_model 5.12.8-ur5e e-series" "check_model 5.22.2-ur7e e-series"
  "check_model 5.15.2-ur10e e-series" "check_model 5.25.1-ur12e e-series" "check_model 5.25.1-ur16e e-series"
  "check_model 5.25.1-ur8long e-series" "check_model 5.25.1-ur15 e-series" "check_model 5.25.1-ur18 e-series"
  "check_model 5.25.1-ur20 e-series" "check_model 5.25.1-ur30 e-series"
  "check_model 10.11.0-ur3e polyscopex" "check_model 10.11.0-ur5e polyscopex" "check_model 10.11.0-ur7e polyscopex"
  "check_model 10.11.0-ur10e polyscopex" "check_model 10.12.1-ur12e polyscopex"
  "check_model 10.12.1-ur16e polyscopex" "check_model 10.12.1-ur8long polyscopex"
  "check_model 10.12.1-ur15 polyscopex" "check_model 10.12.1-ur18 polyscopex" "check_model 10.12.1-ur20 polyscopex"
  "check_model 10.12.1-ur30 polyscopex"
)
# URSim "latest" is the newest 5.x release; the newest fields the client library asks for
# (target_gravity, target_base_acceleration, control_step, target_base_wrench) came with 5.26.0.
LATEST_5X=5.26.0

if [ "${URCL_ROW:-}" = list ]; then
  printf '%-12s %-16s %s\n' job row programs; for r in "${ci_matrix[@]}"; do printf '%-12s %-16s %s\n' $r; done
  exit 0
fi
# ---- a network namespace of the run's own (URCL_NETNS=0: the machine's)
# The library's test clients listen on 50001-50004 (reverse, script sender, trajectory, script
# command), inside Linux's ephemeral port range: any outgoing connection on the machine (the
# library's own RTDE, primary and dashboard clients, the robot's connections back to it) may get
# one of them as its local port, and a test's bind then fails for as long as that connection
# lives (two cases of a 5.9.4 run hung 180 s on "Address already in use"). The run therefore gets
# a namespace with only loopback in it, where those four ports are reserved from the ephemeral
# range. Needs root, unshare(1) and ip(8); without them the run goes on in the machine's namespace.
if [ "${URCL_NETNS:-1}" = 1 ] && [ -z "${URCL_IN_NETNS:-}" ]; then
  if [ "$(id -u)" = 0 ] && command -v unshare >/dev/null && command -v ip >/dev/null; then
    # shellcheck disable=SC2016
    exec env URCL_IN_NETNS=1 unshare --net -- bash -c \
      'ip link set lo up && sysctl -qw net.ipv4.ip_local_reserved_ports=50001-50004 && exec "$@"' \
      urcl-netns "$0" "$@"
  fi
  echo "note: not root, or no unshare/ip: running in the machine's network namespace"
fi
if [ "${URCL_ROW:-}" = all ] || [[ "${URCL_ROW:-}" == *" "* ]]; then
  # the seven run_tests rows of UR's CI (or the rows listed), one after the other, then one table
  all_out=$(mktemp -d); all_rc=0; lines=()
  for r in "${ci_matrix[@]}"; do
    read -r j name folder <<<"$r"
    if [ "$URCL_ROW" = all ]; then [ "$j" = run_tests ] || continue
    else [[ " $URCL_ROW " == *" $name "* ]] || continue; fi
    echo "== $name"
    URCL_ROW="$name" "$0" "$@" >"$all_out/$name.log" 2>&1 || all_rc=1
    sums=$(grep -E "^[0-9]+ passed, [0-9]+ failed, [0-9]+ skipped" "$all_out/$name.log" | tail -1)
    read -r np _ nf _ ns _ <<<"${sums:-? passed, ? failed, ? skipped}"
    ex=$(grep -oE "^examples: [0-9]+ of [0-9]+" "$all_out/$name.log" | tail -1 | cut -d' ' -f2-)
    lines+=("$(printf '| %-16s | %-10s | %6s | %6s | %7s | %-8s |' "$name" "$folder" "$np" "$nf" "$ns" "${ex:--}")")
    grep -E "^    " "$all_out/$name.log" | sed "s/^/  /"
  done
  echo
  printf '| %-16s | %-10s | %6s | %6s | %7s | %-8s |\n' row programs passed failed skipped examples
  printf '|------------------|------------|--------|--------|---------|----------|\n'
  printf '%s\n' "${lines[@]}"
  echo "row logs in $all_out"
  exit $all_rc
fi

src="$(cd "${1:?usage: tools/urcl-integration.sh PATH_TO_CHECKOUT [binary ...]}" && pwd)"; shift
repo="$(cd "$(dirname "$0")/.." && pwd)"
host="${URCL_HOST:-127.0.0.171}"
case "$host" in 127.*) ;; *) echo "URCL_HOST must be a loopback address (127.x.y.z), not $host" >&2; exit 2 ;; esac
host_re="^${host//./\\.}:"
limit="${URCL_TIMEOUT:-600}"
per_test="${URCL_TEST_TIMEOUT:-180}"
mode="${URCL_MODE:-ci}"
case "$mode" in ci|per-test|binary) ;; *) echo "URCL_MODE must be ci, per-test or binary" >&2; exit 2 ;; esac

# ---- the CI matrix row, model and version
program_folder=e-series
only_tests=""
if [ -n "${URCL_ROW:-}" ]; then
  job=""
  for r in "${ci_matrix[@]}"; do
    read -r j name folder <<<"$r"
    [ "$name" = "$URCL_ROW" ] && { job=$j; program_folder=$folder; break; }
  done
  [ -n "$job" ] || { echo "URCL_ROW=$URCL_ROW is no row of UR's CI matrix (URCL_ROW=list shows them)" >&2; exit 2; }
  row_version=${URCL_ROW%%-*}; row_model=${URCL_ROW#*-}
  export URSIM_VERSION="$row_version"
  URCL_MODEL="$row_model"
  if [ "$job" = check_model ]; then
    # robot_model_check: ctest -R PrimaryClientTest.test_robot_type, with ROBOT_MODEL and URSIM_VERSION
    export ROBOT_MODEL="$row_model"; only_tests="PrimaryClientTest.test_robot_type"
  else
    unset ROBOT_MODEL  # run_tests gives ctest only URSIM_VERSION
  fi
fi
model_given=${URCL_MODEL:-${ROBOT_MODEL:-}}
model=${model_given:-ur3e}
model=${model,,}
programs="$src/tests/resources/dockerursim/programs/$program_folder"
programs_args=(--programs "$programs")
# a checkout without the folder (older ones have no programs/polyscopex): no --programs
[ -d "$programs" ] || programs_args=()

polyscope="${URCL_POLYSCOPE_VERSION:-}"
if [ -z "$polyscope" ] && [ -n "${URSIM_VERSION:-}" ]; then
  case "$URSIM_VERSION" in
    latest) polyscope=$LATEST_5X ;;
    3.*|5.*|10.*) polyscope=$URSIM_VERSION ;;
    *) echo "URSIM_VERSION=$URSIM_VERSION: not a URSim version (X.Y.Z or latest)" >&2; exit 2 ;;
  esac
fi
case " ${EMU_ARGS:-} " in *" --polyscope-version"*) polyscope="" ;; esac
# PolyScope X (10.x) serves no dashboard: the emulator is up when RTDE and the Robot API listen
ready_port=29999
case "${polyscope:-${URSIM_VERSION:-}}" in
  10.*) ready_port=80
        case " ${EMU_ARGS:-} " in *" --robot-api-port "*)
          ready_port=$(sed -E 's/.*--robot-api-port ([0-9]+).*/\1/' <<<" ${EMU_ARGS:-} ") ;; esac ;;
esac

# ---- the emulator command
if [ -n "${RTDE_EMU:-}" ]; then
  read -r -a emu <<<"$RTDE_EMU"
elif [ -x "$repo/.venv/bin/rtde-emu" ]; then
  emu=("$repo/.venv/bin/rtde-emu")
else
  # a git worktree has no .venv of its own: use the main work tree's interpreter on this checkout
  common="$(git -C "$repo" rev-parse --path-format=absolute --git-common-dir 2>/dev/null || true)"
  py="${common%/.git}/.venv/bin/python"
  [ -n "$common" ] && [ -x "$py" ] || { echo "no $repo/.venv/bin/rtde-emu and no main work tree .venv: run 'make test' (or 'make run') once first, or set RTDE_EMU" >&2; exit 2; }
  emu=("$py" -m rtde_emu)
fi
export PYTHONPATH="$repo${PYTHONPATH:+:$PYTHONPATH}"
"${emu[@]}" --help >/dev/null 2>&1 || { echo "cannot run the emulator: ${emu[*]} --help fails" >&2; exit 2; }
robot_args=()
if "${emu[@]}" --help 2>/dev/null | grep -q -- '--robot[ =]'; then
  robot_args=(--robot "$model")
elif [ "$model" != ur3e ]; then
  echo "this rtde-emu has no --robot option: it emulates a UR3e only, not $model" >&2; exit 2
fi
version_args=()
[ -n "$polyscope" ] && version_args=(--polyscope-version "$polyscope")

# ---- the test binaries (ctest's order)
bins=("$@")
[ ${#bins[@]} -eq 0 ] && bins=(rtde_tests dashboard_client_g5_tests dashboard_client_x_tests
  spline_tests_urcap spline_tests_headless ur_driver_tests_urcap ur_driver_tests_headless
  external_control_program_tests_urcap external_control_program_tests_headless
  trajectory_streaming_tests_headless instruction_executor_test_urcap instruction_executor_test_headless
  primary_client_test_headless ur_driver_deprecated_constructor_test)
[ -n "$only_tests" ] && bins=(primary_client_test_headless)

build="$src/build-it"
# googletest: URCL_GTEST_SRC (a source tree of the version the checkout's tests/CMakeLists.txt
# pins, which UR's CI downloads), else Debian's package. The version matters on PolyScope X: a
# GTEST_SKIP in SetUpTestSuite (the _urcap suites there) skips the suite's tests from
# googletest 1.13 on, while older versions still run their bodies, which then crash.
if [ -n "${URCL_GTEST_SRC:-}" ]; then
  gtest_src="$(cd "$URCL_GTEST_SRC" && pwd)"
else
  if ! dpkg -s googletest >/dev/null 2>&1 || ! command -v cmake >/dev/null || ! command -v g++ >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq googletest cmake g++ >/dev/null
  fi
  gtest_src=$(dpkg -L googletest | grep -E '/src/googletest$' | head -1)
fi
pinned=$(grep -A3 "FetchContent_Declare" "$src/tests/CMakeLists.txt" | grep -oE "GIT_TAG +v[0-9.]+" | grep -oE "[0-9.]+$")
used=$(grep -oE "GOOGLETEST_VERSION [0-9.]+" "$gtest_src/CMakeLists.txt" 2>/dev/null | grep -oE "[0-9.]+$")
[ -n "$pinned" ] && [ "$pinned" != "$used" ] &&
  echo "note: googletest $used (UR's CI builds with $pinned; set URCL_GTEST_SRC to a $pinned source tree)"
missing=0
for b in "${bins[@]}"; do [ -x "$build/tests/$b" ] || missing=1; done
[ "$(cat "$build/.gtest_src" 2>/dev/null)" = "$gtest_src" ] || missing=1
if [ $missing -eq 1 ]; then
  mkdir -p "$build"
  (cd "$build" && cmake .. -DCMAKE_BUILD_TYPE=Release -DBUILDING_TESTS=ON -DINTEGRATION_TESTS=ON \
      -DFETCHCONTENT_SOURCE_DIR_GOOGLETEST="$gtest_src" -DFETCHCONTENT_FULLY_DISCONNECTED=ON >/dev/null &&
    nice -n 10 make -j2 "${bins[@]}" >/dev/null) || { echo "build failed" >&2; exit 2; }
  echo "$gtest_src" >"$build/.gtest_src"
fi

if ss -ltn | awk '{print $4}' | grep -q "$host_re"; then
  echo "something already listens on $host; pick another URCL_HOST" >&2; exit 2
fi

filter="${URCL_FILTER:-*}-*connect_non_running_robot*:DashboardClientTestX.connect:*fake_server*:*destroy_client_after_server_stops_sending*:RTDEClientTest.test_initialization:PrimaryClientFakeTest.*"
out=$(mktemp -d)
tp=0; tf=0; ts=0; rows=()
emu_pid=""
emu_n=0
stop_emu() { if [ -n "$emu_pid" ]; then kill "$emu_pid" 2>/dev/null; wait "$emu_pid" 2>/dev/null; emu_pid=""; fi; }
trap stop_emu EXIT

start_emu() {  # $1: log file
  # shellcheck disable=SC2086
  "${emu[@]}" --host "$host" "${programs_args[@]}" --remote-control-disabled \
    --scene "$repo/rtde_emu/models/scenes/bare.xml" "${robot_args[@]}" "${version_args[@]}" ${EMU_ARGS:-} \
    >"$1" 2>&1 &
  emu_pid=$!
  emu_n=$((emu_n+1))
  for _ in $(seq 300); do
    ss -ltn | awk '{print $4}' | grep -q "${host_re}${ready_port}$" && ss -ltn | awk '{print $4}' | grep -q "${host_re}30004$" && return 0
    kill -0 "$emu_pid" 2>/dev/null || break
    sleep 0.1
  done
  echo "the emulator did not come up (see $1)" >&2
  return 1
}

echo "mode $mode; model $model${robot_args[*]:+ (${robot_args[*]})}; URSIM_VERSION=${URSIM_VERSION:-<unset>}" \
  "ROBOT_MODEL=${ROBOT_MODEL:-<unset>}; PolyScope ${polyscope:-default}; programs $program_folder; host $host"
if [ "$mode" = ci ]; then
  start_emu "$out/emulator.log" || exit 2
fi

for b in "${bins[@]}"; do
  [ "$mode" = ci ] || start_emu "$out/$b.emu.log" || exit 2
  extra=()
  case "$b" in *_urcap) extra=(--headless false) ;; *_headless) extra=(--headless true) ;; esac
  start=$(date +%s)
  p=0; f=0; s=0; note=""
  if [ "$mode" = binary ]; then
    (cd "$src/tests" && timeout "$limit" "$build/tests/$b" --robot_ip "$host" "${extra[@]}" \
        --gtest_brief=1 --gtest_filter="$filter") >"$out/$b.log" 2>&1
    rc=$?
    p=$(grep -oE "\[  PASSED  \] [0-9]+" "$out/$b.log" | grep -oE "[0-9]+$" || true); p=${p:-0}
    f=$(grep -E "^\[  FAILED  \] [A-Za-z]" "$out/$b.log" | sort -u | wc -l)
    s=$(grep -oE "\[  SKIPPED \] [0-9]+ test" "$out/$b.log" | grep -oE "[0-9]+" | head -1 || true); s=${s:-0}
    if [ $rc -eq 124 ]; then f=$((f+1)); note=" (did not finish in $limit s)";
    elif [ $rc -ne 0 ] && [ "$f" -eq 0 ]; then f=1; note=" (exit status $rc)"; fi
    grep -E "^\[  FAILED  \] [A-Za-z]" "$out/$b.log" | sort -u | sed "s/^/    $b: /"
  else
    # one process per test case, as UR's CMake registers them (gtest_add_tests: ctest runs each alone)
    tests=$(cd "$src/tests" && "$build/tests/$b" --gtest_list_tests --gtest_filter="$filter" |
      awk '/^[^ ]/ {suite=$1} /^  / {print suite $1}')
    [ -n "$only_tests" ] && tests="$only_tests"
    : >"$out/$b.log"
    for t in $tests; do
      if [ -n "$emu_pid" ] && ! kill -0 "$emu_pid" 2>/dev/null; then
        note=" (the emulator exited during the run)"
      fi
      (cd "$src/tests" && timeout "$per_test" "$build/tests/$b" --robot_ip "$host" "${extra[@]}" \
          --gtest_filter="$t") >"$out/$b.$t.log" 2>&1
      rc=$?
      if [ $rc -eq 0 ] && grep -q "^\[  SKIPPED \] 1 test" "$out/$b.$t.log"; then s=$((s+1)); r=skipped
      elif [ $rc -eq 0 ]; then p=$((p+1)); r=passed
      elif [ $rc -ne 124 ] && grep -q "^\[  PASSED  \] 1 test" "$out/$b.$t.log"; then
        # the test passed; the client process then died on its way out (its own teardown)
        p=$((p+1)); r="passed, then the client exited with status $rc"
        echo "    $b: $t passed, then the client exited with status $rc"
      elif [ $rc -eq 124 ]; then f=$((f+1)); r="FAILED (did not finish in $per_test s)"; echo "    $b: $t did not finish in $per_test s"
      else f=$((f+1)); r=FAILED; echo "    $b: $t failed"; fi
      echo "$t $r" >>"$out/$b.log"
    done
  fi
  secs=$(( $(date +%s) - start ))
  [ "$mode" = ci ] || stop_emu
  rows+=("$(printf '| %-40s | %6s | %6s | %7s | %5s s |%s' "$b" "$p" "$f" "$s" "$secs" "$note")")
  tp=$((tp+p)); tf=$((tf+f)); ts=$((ts+s))
done
if [ "$mode" = ci ] && [ -n "$emu_pid" ] && ! kill -0 "$emu_pid" 2>/dev/null; then
  echo "the emulator exited during the run (see $out/emulator.log)"; tf=$((tf+1))
fi

# ---- UR's examples (URCL_EXAMPLES=1): the CI job's "run examples" step after ctest,
# ./run_examples.sh ROBOT_IP 1: every example executable, in the folder's order, each with the
# robot's address and 1 (seconds to run), from the checkout's root, on the same robot
ex_rows=(); ep=0; ef=0
if [ "${URCL_EXAMPLES:-0}" = 1 ] && [ -z "$only_tests" ]; then
  mapfile -t ex_targets < <(grep -oE "add_executable\(\s*[A-Za-z0-9_]+" "$src/examples/CMakeLists.txt" |
    sed -E 's/add_executable\(\s*//')
  (cd "$build" && nice -n 10 make -j2 "${ex_targets[@]}" >/dev/null) || { echo "examples build failed" >&2; exit 2; }
  [ -n "$emu_pid" ] || start_emu "$out/examples.emu.log" || exit 2
  for e in "$build"/examples/*; do
    [ -f "$e" ] && [ -x "$e" ] || continue
    name=$(basename "$e")
    start=$(date +%s)
    (cd "$src" && timeout "$per_test" "$e" "$host" 1) >"$out/example.$name.log" 2>&1
    rc=$?
    secs=$(( $(date +%s) - start ))
    if [ $rc -eq 0 ]; then ep=$((ep+1)); r=ran; else ef=$((ef+1)); r="FAILED (exit status $rc)"; echo "    example $name failed (exit status $rc)"; fi
    ex_rows+=("$(printf '| %-40s | %-24s | %5s s |' "$name" "$r" "$secs")")
    sleep 1  # as run_examples.sh: no reconnect too fast
  done
fi
stop_emu

echo
printf '| %-40s | %6s | %6s | %7s | %7s |\n' binary passed failed skipped time
printf '|%s|%s|%s|%s|%s|\n' "$(printf -- '-%.0s' {1..42})" "--------" "--------" "---------" "---------"
printf '%s\n' "${rows[@]}"
if [ ${#ex_rows[@]} -gt 0 ]; then
  echo
  printf '| %-40s | %-24s | %7s |\n' example result time
  printf '|%s|%s|%s|\n' "$(printf -- '-%.0s' {1..42})" "$(printf -- '-%.0s' {1..26})" "---------"
  printf '%s\n' "${ex_rows[@]}"
  echo "examples: $ep of $((ep+ef)) ran to their end"
fi
echo "logs in $out"
echo "$tp passed, $tf failed, $ts skipped"
[ "$tf" -eq 0 ] && [ "$ef" -eq 0 ]
