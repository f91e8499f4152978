# vkparallax: the common jobs. `make demo` and `make test` do all setup themselves.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
# Debian packages: the Vulkan runtime and lavapipe for everything; compilers, the validation
# layer, a virtual display and a browser for the tests.
APT_CORE := mesa-vulkan-drivers libvulkan1
APT_PACKAGES := $(APT_CORE) glslang-tools spirv-tools vulkan-validationlayers \
	vulkan-tools xvfb xdotool libegl1 libegl-mesa0 libgl1-mesa-dri chromium chromium-driver
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
GLSL_SRC := $(wildcard glsl/*.comp)
GLSL_INC := $(filter-out glsl/abi.glsl,$(wildcard glsl/*.glsl))
SPIRV := $(patsubst glsl/%.comp,spirv/%.spv,$(GLSL_SRC))
OUT ?= out
# The suite runs on lavapipe (CI has no GPU; a test asserts the device is llvmpipe).
LVP_ICD := $(firstword $(wildcard /usr/share/vulkan/icd.d/lvp_icd.*.json))
TEST_ENV := VKPARALLAX_VALIDATE=1 VKPARALLAX_EXPECT_DEVICE=llvmpipe VKPARALLAX_STRICT=1 \
	$(if $(LVP_ICD),VK_DRIVER_FILES=$(LVP_ICD) VK_ICD_FILENAMES=$(LVP_ICD))

.PHONY: setup system system-core venv venv-core demo test lint format shaders spirv-val bench \
	bench-quick clean

setup: system venv

# Debian packages, installed only when one is missing (apt-get update once); Debian's own
# python3 needs python3-venv for the virtual environment.
define apt_install
	@missing=""; for p in $(1); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	python3 -c "import ensurepip, venv" 2>/dev/null || missing="$$missing python3-venv"; \
	if [ -n "$$missing" ]; then \
		echo "installing system packages:$$missing"; \
		$(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; \
	fi
endef

system:
	$(call apt_install,$(APT_PACKAGES))

system-core:
	$(call apt_install,$(APT_CORE))

# Two markers: .installed-core is the package alone (what `make demo` needs), .installed is
# the dev extra, which holds every other extra too (what `make test` needs).
$(VENV)/.installed-core: pyproject.toml
	[ -x $(PY) ] || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e .
	touch $@

$(VENV)/.installed: pyproject.toml
	[ -x $(PY) ] || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $@ $(VENV)/.installed-core

venv: $(VENV)/.installed

venv-core: $(VENV)/.installed-core

# The default render and the seed's 2x2 mode grid, as PNGs in $(OUT)/: the core install only.
demo: system-core venv-core
	@mkdir -p $(OUT)
	$(VENV)/bin/vkparallax render -o $(OUT)/default.png
	$(VENV)/bin/vkparallax render --grid -o $(OUT)/grid.png
	@echo "wrote $(OUT)/default.png and $(OUT)/grid.png"

# The whole suite on lavapipe with the Khronos validation layer on, one pytest worker per core
# (pytest-xdist; at most 4): most tests are single-threaded Python, process start-up and shader
# compilation, so two workers on 2 cores took the suite from 55 to 19 minutes beside other work.
# A file's tests stay on one worker (--dist loadfile: module fixtures, Xvfb, Ray start once).
# TEST_WORKERS=0 runs it in one process.
TEST_WORKERS ?= $(shell n=$$(nproc 2>/dev/null || echo 1); [ $$n -gt 4 ] && n=4; echo $$n)
test: setup
	$(TEST_ENV) $(PY) -m pytest -q $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile) tests

LINT_PATHS := vkparallax tests tools

# ruff and mypy are pinned in the dev extra, so the checks cannot drift with versions. mypy
# checks the package ([tool.mypy] in pyproject.toml); its cache (.mypy_cache) makes a second
# run about a second.
lint: venv
	$(VENV)/bin/ruff check $(LINT_PATHS)
	$(VENV)/bin/ruff format --check $(LINT_PATHS)
	$(PY) -m mypy

format: venv
	$(VENV)/bin/ruff format $(LINT_PATHS)
	$(VENV)/bin/ruff check --fix $(LINT_PATHS)

# GLSL -> SPIR-V (committed, shipped in the package). glsl/abi.glsl (constants shared with
# Python) is generated from vkparallax/render/abi.py first.
shaders: glsl/abi.glsl $(SPIRV)

glsl/abi.glsl: vkparallax/render/abi.py vkparallax/scene.py vkparallax/environment/irradiance.py | venv-core
	$(PY) -m vkparallax.render.abi > $@.tmp && mv $@.tmp $@

spirv/%.spv: glsl/%.comp $(GLSL_INC) glsl/abi.glsl
	glslangValidator -V --target-env vulkan1.1 -Iglsl -o $@ $<

spirv-val: $(SPIRV)
	for f in $(SPIRV); do spirv-val --target-env vulkan1.1 $$f || exit 1; done

# The full sweep behind BENCHMARKS.md (long on lavapipe) and the two-minute one.
bench: setup
	$(VENV)/bin/vkparallax bench --methods pom --modes 2,3

bench-quick: setup
	$(VENV)/bin/vkparallax bench --quick

clean:
	rm -rf $(OUT) build dist *.egg-info tests/_failures
