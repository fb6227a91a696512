# Entry points. Each one does its own set-up (packages, configure, build), so a fresh Debian 12 machine
# needs nothing but `make demo` or `make test`.
BUILD_DIR ?= build
JOBS      ?= $(shell nproc)
# Warnings are errors in CI (CI=true is set by the CI runner); locally they are warnings.
WERROR    ?= $(if $(filter true 1,$(CI)),ON,OFF)
CMAKE_ARGS ?=
# ccache hits across clones in different folders (CI builds a fresh clone on the same machine).
export CCACHE_BASEDIR := $(CURDIR)
export CCACHE_NOHASHDIR := true

.PHONY: all deps configure build demo test bench fuzz format format-check clean

all: build

deps:
	@bash scripts/install-deps.sh
	@# The viewer's npm packages, exactly as pinned by its lockfile (again only when the lockfile changed).
	@if [ ! -f viewer/node_modules/.package-lock.json ] || [ viewer/package-lock.json -nt viewer/node_modules/.package-lock.json ]; then \
	  echo "npm ci (viewer/)"; cd viewer && npm ci --no-audit --no-fund --loglevel=error; fi

configure: deps
	@cmake -S . -B $(BUILD_DIR) -G Ninja -DHCM_WERROR=$(WERROR) $(CMAKE_ARGS) > $(BUILD_DIR).configure.log 2>&1 \
	  || { cat $(BUILD_DIR).configure.log; exit 1; }

build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

# The demo exits 1 when it ran but missed its acceptance (a part left, a collision, a speed-limit
# violation; the summary says which): that is a result, not a broken build, so only other codes fail here.
demo: build
	@$(BUILD_DIR)/bin/hcm demo --report $(BUILD_DIR)/demo-report; rc=$$?; \
	  if [ $$rc -eq 1 ]; then echo "hcm demo: ran, acceptance not met (exit 1; see the summary above)"; fi; \
	  [ $$rc -le 1 ]

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS) --timeout 600

bench: build
	@mkdir -p bench/results
	@set -e; for b in $(BUILD_DIR)/bin/hcm-bench-*; do \
	  [ -x "$$b" ] || continue; name=$${b##*/hcm-bench-}; \
	  echo "== $$name"; "$$b" --json bench/results/$$name.json; done

# Fuzz the JSON decoders for a bounded time (not part of `make test`).
FUZZ_SECONDS ?= 60
fuzz:
	@HCM_FUZZ=1 bash scripts/install-deps.sh
	@CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DHCM_BUILD_FUZZ=ON -DHCM_BUILD_BENCH=OFF \
	  -DHCM_BUILD_TESTS=OFF > build-fuzz.configure.log 2>&1 || { cat build-fuzz.configure.log; exit 1; }
	@cmake --build build-fuzz -j $(JOBS) --target hcm-fuzz-json
	@mkdir -p build-fuzz/corpus && cp tests/data/interface/good/*.json tests/data/interface/bad/*.json build-fuzz/corpus/
	build-fuzz/bin/hcm-fuzz-json -max_total_time=$(FUZZ_SECONDS) build-fuzz/corpus

# The C++ sources as the checked-in .clang-format wants them (Debian 12's clang-format 14).
FORMATTED = git ls-files '*.cpp' '*.hpp' '*.h' '*.cc'
format: deps
	@$(FORMATTED) | xargs clang-format -i

# Fails, naming every file and line, when a source is not formatted (CI runs it before the tests).
format-check: deps
	@$(FORMATTED) | xargs clang-format --dry-run --Werror

clean:
	rm -rf $(BUILD_DIR) build-fuzz $(BUILD_DIR).configure.log build-fuzz.configure.log
