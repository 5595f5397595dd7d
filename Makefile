# soft_arm: the two Quick start commands are `make run` and `make test`.
SHELL := /bin/bash
ENV := scripts/with_env.sh

.PHONY: setup run test docker-test lint bench bench-env clean

setup:            ## venv + pinned wheels + colcon build (idempotent, quick when nothing changed)
	@bash scripts/setup.sh

LAUNCH := ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph
run: setup        ## the main job (see README); on failure it names launch_graph's own exit code
	@$(ENV) $(LAUNCH) $(ARGS); rc=$$?; if [ $$rc -ne 0 ]; then \
	  echo "make run: launch_graph exited with code $$rc: $$($(ENV) $(LAUNCH) --explain-exit $$rc)" >&2; \
	  echo "make run: (make itself then exits with 2; scripts/with_env.sh $(LAUNCH) ... returns $$rc)" >&2; fi; \
	  exit $$rc

# make test spreads the tests over TEST_WORKERS processes (pytest-xdist; worksteal: an idle worker takes
# tests queued on a busy one, so one long file does not hold the run up) and lists the slowest tests.
# TEST_WORKERS=0: one process.
TEST_WORKERS ?= 2
test: setup       ## the test suite (what .ci/run runs); "no tests collected" (pytest exit 5) fails
	@$(ENV) python -m pytest -n $(TEST_WORKERS) --dist worksteal --durations=30 tests ros2_ws/src/*/test $(PYTEST_ARGS); rc=$$?; \
	  if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests" >&2; exit 1; fi; exit $$rc

docker-test: setup  ## the image built and the graph run in it, one container per node (scripts/docker_test.sh)
	@bash scripts/docker_test.sh

lint: setup
	@$(ENV) ruff check .

bench: setup bench-env  ## benchmarks -> bench/results.json and bench/results.md
	@$(ENV) python -m bench.run $(ARGS)

bench-env:        ## PyElastica in a venv of its own (.venv-bench), for the side-by-side benchmark only
	@test -x .venv-bench/bin/python || python3 -m venv .venv-bench
	@.venv-bench/bin/python -c "import elastica" 2>/dev/null || \
	  .venv-bench/bin/pip install --quiet --disable-pip-version-check -r requirements/bench.txt

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log
