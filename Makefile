# Two commands for a newcomer: `make demo` and `make test`. Both create .venv if it
# is missing and install palpate into it (editable, with the test extras).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.palpate-installed
DEMO_OUT ?= demo-output
LIVE_OUT ?= live-demo
LIVE_PORT ?= 49152
LIVE_PRESSURE_PORT ?= 49153
LIVE_SECONDS ?= 10
CONTROL_OUT ?= control-demo
# the public TMTDyn recordings (docs/validation.md); override: make validate-real TMTDYN=/path
TMTDYN ?= ../shared/data/tmtdyn
VALIDATION_OUT ?= validation-output
CALIBRATION_OUT ?= calibration-output
TMTDYN_INSTANTS := 8.7 15.15 21.7 26.2 31.1 35.1 39.2 44.6 50.9

.PHONY: install demo live-demo control-demo test test-realtime lint bench bench-full clean-cache help validate-real calibrate-real

help:
	@echo "make demo   - simulate the paper's experiment, image it, write $(DEMO_OUT)/index.html"
	@echo "make live-demo - a fake Net F/T on loopback, palpate live --view, writes $(LIVE_OUT)/view.rrd"
	@echo "make control-demo - palpate sim-plant <-> palpate control on loopback, writes $(CONTROL_OUT)/"
	@echo "make test-realtime - the real-time closed loop sim-plant <-> control (left out of make test)"
	@echo "make test   - run the whole test suite"
	@echo "make bench  - run the benchmarks and write benchmarks/results.md"
	@echo "make validate-real  - validate the shipped tmtdyn-stiff-flop config on the TMTDyn recordings ($(TMTDYN))"
	@echo "make calibrate-real - re-fit that config from the recordings into $(CALIBRATION_OUT)/ (never the package)"

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@# --no-compile: pip would compile the packages' bytecode on one core (~27 s of CPU);
	@# it is compiled below on the other core while this one compiles the kernels
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile -e '.[test]'
	@# compile the kernels now, not on the first run (docs/numerics.md, "Compilation")
	@set -e; $(BIN)/python -m compileall -qq -j 1 src "$$($(BIN)/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')" \
	    >/dev/null 2>&1 & bytecode=$$!; \
	echo '$(BIN)/python -c "from palpate.rod.precompile import precompile; precompile()"'; \
	$(BIN)/python -c "from palpate.rod.precompile import precompile; precompile()"; \
	echo '$(BIN)/python -c "from palpate.sim.precompile import precompile; precompile()"'; \
	$(BIN)/python -c "from palpate.sim.precompile import precompile; precompile()"; \
	wait $$bytecode || true
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/palpate demo -o $(DEMO_OUT) --force

# A twin run served by a fake Net F/T (sim-sensor, in the background) and estimated live,
# with the 3-D view (a window where there is a display) recorded to $(LIVE_OUT)/view.rrd.
live-demo: $(STAMP)
	@$(BIN)/python -c "import rerun" 2>/dev/null || $(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[live]'
	@mkdir -p $(LIVE_OUT)
	@test -f $(LIVE_OUT)/twin/manifest.json || $(BIN)/palpate simulate -o $(LIVE_OUT)/twin --scenarios I --repeats 1 --force -q
	@set -e; run=$$(ls $(LIVE_OUT)/twin/*.csv | head -n 1); \
	$(BIN)/palpate sim-sensor --run $$run --netft-port $(LIVE_PORT) \
	    --pressure-to 127.0.0.1:$(LIVE_PRESSURE_PORT) --loop --duration $$(( $(LIVE_SECONDS) + 30 )) \
	    --loss 0.002 --jitter-ms 0.5 --seed 1 & sim=$$!; \
	trap 'kill $$sim 2>/dev/null || true' EXIT; \
	$(BIN)/palpate live --robot stiff-flop --netft 127.0.0.1:$(LIVE_PORT) \
	    --pressure-udp 127.0.0.1:$(LIVE_PRESSURE_PORT) -o $(LIVE_OUT)/live.csv --force \
	    --duration $(LIVE_SECONDS) --view --save $(LIVE_OUT)/view.rrd; \
	kill $$sim 2>/dev/null || true; wait $$sim 2>/dev/null || true
	@echo "open the recording with: $(BIN)/rerun $(LIVE_OUT)/view.rrd"

# the controller live against the twin served as a plant (docs/control.md §8); --realtime
# asks for SCHED_FIFO (a warning, and a slower loop, where it is not granted)
control-demo: $(STAMP)
	@mkdir -p $(CONTROL_OUT)
	@set -e; \
	$(BIN)/palpate sim-plant --netft-port $(LIVE_PORT) --command-port $$(( $(LIVE_PORT) + 2 )) \
	    --pressure-to 127.0.0.1:$(LIVE_PRESSURE_PORT) --duration 40 --wait 30 --realtime \
	    -o $(CONTROL_OUT)/plant-truth.csv --overwrite & plant=$$!; \
	trap 'kill $$plant 2>/dev/null || true' EXIT; \
	$(BIN)/palpate control --robot stiff-flop --netft 127.0.0.1:$(LIVE_PORT) \
	    --pressure-udp 127.0.0.1:$(LIVE_PRESSURE_PORT) --pressure-out 127.0.0.1:$$(( $(LIVE_PORT) + 2 )) \
	    --duration 30 --realtime -o $(CONTROL_OUT)/control.csv --overwrite; \
	wait $$plant 2>/dev/null || true

# two workers, one test file each at a time (a file's module fixtures are computed once), in
# collection order (tests/conftest.py puts the longest first; xdist would order them by test count);
# the suite is mostly one-threaded, so this halves its wall time on 2 cores (docs/architecture.md, "Tests")
test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder

# the real-time closed loop (sim-plant <-> control), left out of `make test` (docs/control.md)
test-realtime: $(STAMP)
	PALPATE_REALTIME_TESTS=1 $(BIN)/python -m pytest -q -m realtime

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

# make bench plus the long cases (a 10,000,000-row estimate: peak memory; a few minutes more)
bench-full: $(STAMP)
	$(BIN)/python benchmarks/run_all.py --full

# empty numba's on-disk cache (not needed after an edit: entries are keyed on the sources, docs/numerics.md)
clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete

_tmtdyn_check:
	@test -f $(TMTDYN)/Load1.csv -a -f $(TMTDYN)/NoLoad.csv || { \
	  echo "make: the TMTDyn recordings are not in $(TMTDYN) (expected Load1.csv and NoLoad.csv);"; \
	  echo "      pass their folder: make $(MAKECMDGOALS) TMTDYN=/path/to/tmtdyn"; exit 1; }

# NoLoad is a remount of the rig (its tip tracker sensor was mounted differently): its own
# registration, chosen by name; Load1 is scored against the rig's registration.
validate-real: $(STAMP) _tmtdyn_check
	$(BIN)/palpate validate $(TMTDYN)/NoLoad.csv --robot tmtdyn-stiff-flop --registration NoLoad --at $(TMTDYN_INSTANTS) \
	  --target-position-mm 2.0 -o $(VALIDATION_OUT)/NoLoad-instants --force
	$(BIN)/palpate validate $(TMTDYN)/NoLoad.csv --robot tmtdyn-stiff-flop --registration NoLoad -o $(VALIDATION_OUT)/NoLoad --force
	$(BIN)/palpate validate $(TMTDYN)/Load1.csv --robot tmtdyn-stiff-flop -o $(VALIDATION_OUT)/Load1 --force

# writes $(CALIBRATION_OUT)/tmtdyn-stiff-flop.toml (compare with the shipped configs/tmtdyn-stiff-flop.toml)
# and the held-out split's figures; never into the package
calibrate-real: $(STAMP) _tmtdyn_check
	@mkdir -p $(CALIBRATION_OUT)
	$(BIN)/palpate calibrate $(TMTDYN)/Load1.csv $(TMTDYN)/NoLoad.csv --robot tmtdyn-authors --remount NoLoad \
	  --fit-also moment_scale base_gain --noise-rest 5.5 --cross-validate \
	  -o $(CALIBRATION_OUT)/tmtdyn-stiff-flop.toml --force \
	  --note "Real STIFF-FLOP module of the public TMTDyn recordings (docs/validation.md)." \
	  --note "Recordings from the TMTDyn repository: This product includes software developed by the S.M.Hadi Sadati."
	$(BIN)/python scripts/tmtdyn_heldout.py $(TMTDYN) --out $(CALIBRATION_OUT)/heldout.json
