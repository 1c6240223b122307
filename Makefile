# Entry points of the workspace. `make demo` and `make test` set everything up first (idempotent).
.PHONY: setup demo test bench clean

setup:
	bash tools/setup.sh

demo: setup
	bash -c '. tools/env.sh && python -m saccade_sim.demo'

test: setup
	bash tools/run_tests.sh

bench: setup
	bash -c '. tools/env.sh && python bench/bench_sim.py'

clean:
	rm -rf build install log
