# The two commands a newcomer needs: `make demo` and `make test`. Both set up first.
SHELL := /bin/bash
.PHONY: setup demo test bench clean

setup:
	@bash scripts/setup.sh

demo: setup
	@source env.sh && glocdiff demo

test: setup
	@bash scripts/run_tests.sh

bench: setup
	@source env.sh && glocdiff bench planner

clean:
	rm -rf build install log
