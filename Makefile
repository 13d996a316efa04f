# expcap: the two commands a user needs are `make demo` and `make test`.
BUILD   ?= build
JOBS    ?= $(shell nproc)
WERROR  ?= OFF
CMAKE_FLAGS ?=

.PHONY: all deps configure build demo test bench package install clean

all: build

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DEXPCAP_WERROR=$(WERROR) $(CMAKE_FLAGS) > $(BUILD).configure.log 2>&1 || (cat $(BUILD).configure.log; exit 1)

build: configure
	@cmake --build $(BUILD) -j$(JOBS)

# Generates sample videos with known ground truth and runs the main job on them; results in out/demo/.
# Builds only the expcap program (not the tests and benchmarks it does not run).
demo: configure
	@cmake --build $(BUILD) -j$(JOBS) --target expcap
	@bash scripts/demo.sh $(BUILD)/cli/expcap out/demo

test: build
	@ctest --test-dir $(BUILD) -j$(JOBS) --output-on-failure

# Speed against baselines in the same run; see bench/README.md.
bench: build
	@bash bench/run.sh $(BUILD)

# Debian package of the program, libraries, headers and models (CPack; cmake/ExpcapInstall.cmake).
package: build
	@cd $(BUILD) && cpack -G DEB

# Installs under PREFIX (default /usr/local): find_package(expcap) then works with that prefix.
PREFIX ?= /usr/local
install: build
	@cmake --install $(BUILD) --prefix $(PREFIX)

clean:
	rm -rf $(BUILD) $(BUILD).configure.log
