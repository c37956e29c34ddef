# The two commands of the README: `make demo` (main job) and `make test` (all tests).
SHELL := /bin/bash
.DEFAULT_GOAL := demo
RUN := tools/run.sh
DEMO_SECONDS ?= 30

.PHONY: bootstrap demo test test-fast build clean
bootstrap:
	@tools/bootstrap.sh

demo: bootstrap
	@$(RUN) knit demo --duration $(DEMO_SECONDS)

test: bootstrap
	@$(RUN) python -m pytest

build: bootstrap

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log .venv/.knit-stamps/colcon
