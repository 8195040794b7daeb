# apf_dwa_planner: the two commands of the README are `make demo` and `make test`.
#
#   make demo    set up .venv if needed, run the ROS demo (pictures in out/demo)
#   make test    set up .venv if needed, run every test (core, node, linters, types, colcon)
#   make test-quick  the ROS-free tests only: core and tools, with the doctests (under a minute)
#   make bench   set up .venv if needed, run the benchmarks (figures in out/bench)
#   make bench-maps  only the targets of issue 10 on occupancy maps (out/bench/maps.json;
#                QUICK=1 for a smoke run of a few seconds)
#   make bench-missions  only the targets of issue 15: a robot in a world being mapped (missions
#                in unknown and known maps, 4,000 x 4,000 maps that stream; out/bench/missions.json;
#                QUICK=1 for a smoke run of about two minutes)
#   make bench-compare  the headline figures of issue 8 before the core rewrite (0bb6da3, or
#                BASE=<git revision>) and now, side by side (out/bench/compare.txt)
#   make bench-astar  pyastar2d (an optional extra, installed into .venv from
#                bench/requirements-astar.txt) beside our plan() on the bench's maps
#                (out/bench/astar.json; QUICK=1 for three small maps)
#   make bench-prep  the preparation of the 1,000 x 1,700 and 4,000 x 4,000 maps in fresh
#                processes: medians, ratios to a reference, memory (out/bench/prep.json;
#                PREP_BASE=<git revision> measures that revision too, alternated)
#   make venv    only set up .venv: ROS 2 Jazzy Python wheels and tools from PyPI, then this
#                package as an editable install (edits need no reinstall)
#   make clean   remove build output, caches and out/ (keeps .venv); `make distclean` also .venv
#
# Needs only Python >= 3.10 with venv and pip; no ROS installation. PYTHON=python3.12 picks
# another interpreter for a new .venv.

PYTHON ?= python3
VENV ?= .venv
VENV_PYTHON := $(VENV)/bin/python
STAMP := $(VENV)/.apf_dwa_planner-installed
SCRIPTS := planner apf-dwa-plan demo map_publisher

# Keep DDS discovery on this machine (demo, tests and benchmarks talk only between local
# processes); override with `make demo ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`.
ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export ROS_AUTOMATIC_DISCOVERY_RANGE
# The virtualenv is self-contained: a sourced ROS 2 installation (or another ROS wheel venv's
# start-up variables) must not mix its Python packages and libraries into it.
unexport PYTHONPATH AMENT_PREFIX_PATH LD_LIBRARY_PATH _ROS_WHEELS_BOOTSTRAP_COMPLETE

.PHONY: demo test bench bench-maps bench-missions bench-compare bench-maps-compare bench-astar bench-prep venv clean \
  distclean

demo: venv
	MPLBACKEND=Agg $(VENV_PYTHON) -m apf_dwa_planner.tools.demo

test: venv
	$(VENV_PYTHON) -m pytest test apf_dwa_planner --doctest-modules -q

test-quick: venv
	$(VENV_PYTHON) -m pytest test/core test/tools apf_dwa_planner/core --doctest-modules -q \
	  -m "not process"

bench: venv
	MPLBACKEND=Agg $(VENV_PYTHON) bench/run_all.py

bench-maps: venv
	MPLBACKEND=Agg $(VENV_PYTHON) bench/maps.py $(if $(QUICK),--quick)

bench-missions: venv
	MPLBACKEND=Agg $(VENV_PYTHON) bench/missions.py $(if $(QUICK),--quick)

BASE ?= d5699cc
bench-compare: venv
	MPLBACKEND=Agg $(VENV_PYTHON) bench/compare.py --base $(BASE)

MAPS_BASE ?= 12415ce
bench-maps-compare: venv
	$(VENV_PYTHON) bench/maps_compare.py --base $(MAPS_BASE)

bench-astar: venv
	$(VENV_PYTHON) -m pip install --quiet --disable-pip-version-check -r bench/requirements-astar.txt
	MPLBACKEND=Agg $(VENV_PYTHON) bench/astar_compare.py $(if $(QUICK),--quick)

bench-prep: venv
	$(VENV_PYTHON) bench/map_prep.py $(if $(PREP_BASE),--base $(PREP_BASE))

venv: $(STAMP)

# Re-run only when the package's or the tools' requirements changed.
$(STAMP): setup.py setup.cfg requirements-dev.txt
	@test -x $(VENV_PYTHON) || { echo "Creating $(VENV) with $(PYTHON)"; $(PYTHON) -m venv $(VENV); }
	@$(VENV_PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else "$(VENV) has Python %s; 3.10 or newer is needed: rm -rf $(VENV); make PYTHON=python3.X ..." % sys.version.split()[0])'
	@# colcon and the ament linters must never look inside the virtualenv.
	@touch $(VENV)/COLCON_IGNORE $(VENV)/AMENT_IGNORE
	@echo "Installing ROS 2 Jazzy wheels and tools into $(VENV) (about a minute the first time)"
	$(VENV_PYTHON) -m pip install --quiet --disable-pip-version-check -r requirements-dev.txt
	$(VENV_PYTHON) -m pip install --quiet --disable-pip-version-check -e '.[plot,test]'
	@# setup.cfg sends scripts to lib/apf_dwa_planner for colcon and `ros2 run`; pip's
	@# editable install puts them into $(VENV)/bin, a legacy `setup.py develop` does not.
	@for script in $(SCRIPTS); do \
	  if [ ! -e $(VENV)/bin/$$script ] && [ -e $(VENV)/lib/apf_dwa_planner/$$script ]; then \
	    ln -s ../lib/apf_dwa_planner/$$script $(VENV)/bin/$$script; fi; \
	  test -x $(VENV)/bin/$$script || { echo "error: $(VENV)/bin/$$script was not installed" >&2; exit 1; }; \
	done
	@touch $@

clean:
	rm -rf build install log out .pytest_cache .hypothesis *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
