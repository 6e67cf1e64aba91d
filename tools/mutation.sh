#!/usr/bin/env bash
# Mutation testing of the numerical core with mutmut (pinned in requirements.txt).
#
#   tools/mutation.sh            # a fresh run: mutate, test, print the score and the survivors
#   tools/mutation.sh --resume   # continue a run (mutmut re-tests only changed code, not old survivors)
#   tools/mutation.sh --report   # only the report of the last run
#   tools/mutation.sh --confirm  # re-judge each survivor of the last run alone (tools/mutation_confirm.py)
#
# mutmut 3 imports the code it mutates from ./src, so the four packages and
# the core tests are staged under build/mutation (mtimes kept, so that
# --resume re-tests only what changed). Mutated modules: the model, the plant, the
# feedback law and tracker, CVaR, the metrics and the statistics; the tests
# that judge them are the fast core files listed below (no ROS graph, no
# solver: a mutant is judged in seconds). Compiling is off in the mutants
# (UUV_COMPILE=0): CasADi's own call evaluates the mutated code
# without a gcc run per mutant. Results: build/mutation/mutants/.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/bootstrap.sh
STAGE="build/mutation"
mkdir -p "$STAGE/src" "$STAGE/tests"
for pkg in uuv_msgs_py uuv_sim uuv_feedback uuv_planner; do
  rm -rf "$STAGE/src/$pkg"
  cp -rp "ros_ws/src/$pkg/$pkg" "$STAGE/src/$pkg"
  find "$STAGE/src/$pkg" -name __pycache__ -prune -exec rm -rf {} +
done
TESTS=(conftest.py test_model.py test_physics.py test_contracts.py test_integrate.py test_feedback.py test_cvar.py
       test_metrics_stats.py test_simulation.py test_uncertainty_scenario.py)
for t in "${TESTS[@]}"; do cp -p "tests/$t" "$STAGE/tests/$t"; done
cat > "$STAGE/setup.cfg" <<EOF
[mutmut]
source_paths = src
only_mutate =
    src/uuv_sim/model.py
    src/uuv_sim/integrate.py
    src/uuv_sim/plant.py
    src/uuv_feedback/law.py
    src/uuv_feedback/tracker.py
    src/uuv_planner/cvar.py
    src/uuv_sim/metrics.py
    src/uuv_planner/evaluation/stats.py
pytest_add_cli_args_test_selection =
$(for t in "${TESTS[@]:1}"; do echo "    tests/$t"; done)
pytest_add_cli_args =
    -p no:cacheprovider
    -m not slow
process_isolation = forkserver

[tool:pytest]
testpaths = tests
markers =
    slow: slow
EOF
export UUV_COMPILE=0 UUV_MUTATION=1
cd "$STAGE"
case "${1:-}" in
  --report) ;;
  --confirm) exec python "../../tools/mutation_confirm.py" "${@:2}" ;;
  --resume) mutmut run --max-children "${MUTMUT_CHILDREN:-2}" ;;
  *) rm -rf mutants; mutmut run --max-children "${MUTMUT_CHILDREN:-2}" ;;
esac
python "../../tools/mutation_report.py" mutants
