# Cortex-M4 build of the core, its size and step cost, and the target-side test images
# Copyright (C) 2026 smactl authors
# SPDX-License-Identifier: MIT
#
# Included by the top-level Makefile, which provides CSTD, CWARN, CORE_SRC, CORE_HDR,
# BUILD, VPY and VENV.

ARM_PREFIX ?= arm-none-eabi-
ARM_CC := $(ARM_PREFIX)gcc
ARM_AR := $(ARM_PREFIX)ar
ARM_OBJDUMP := $(ARM_PREFIX)objdump
ARM_SIZE := $(ARM_PREFIX)size

# Soft-float ABI: the core must not need an FPU, and with it any float or double
# shows up as an __aeabi_f*/__aeabi_d* call that the integer-only test detects.
ARM_ARCH := -mcpu=cortex-m4 -mthumb -mfloat-abi=soft
# Per-function sections let the test follow the call graph through relocations.
ARM_CFLAGS := $(ARM_ARCH) -O2 $(CSTD) $(CWARN) -ffunction-sections -fdata-sections -fstack-usage
ARM_DIR := $(BUILD)/arm
ARM_OBJ := $(patsubst firmware/core/%.c,$(ARM_DIR)/core/%.o,$(CORE_SRC))
ARM_LIB := $(ARM_DIR)/libsmacore.a
# The application, built for the same target so that its 1 kHz path is checked too.
ARM_APP_SRC := $(APP_SRC)
ARM_APP_OBJ := $(patsubst %.c,$(ARM_DIR)/app/%.o,$(ARM_APP_SRC))

# Bare-metal images for mps2-an386 (QEMU) and Unicorn: our startup, semihosting and
# linker script, newlib only for memcpy/memset, libgcc for init-time 64-bit division.
ARM_TEST_DIR := tests/arm
ARM_LDSCRIPT := $(ARM_TEST_DIR)/mps2-an386.ld
ARM_LDFLAGS := $(ARM_ARCH) -nostartfiles -T $(ARM_LDSCRIPT) -Wl,--gc-sections
ARM_RUNTIME_OBJ := $(ARM_DIR)/tests/startup.o $(ARM_DIR)/tests/semihost.o
ARM_GOLDEN_ELF := $(ARM_DIR)/golden.elf
ARM_BENCH_ELF := $(ARM_DIR)/bench.elf

# The same golden harness built for the host, under ASan and UBSan.
GOLDEN_HOST := $(ARM_DIR)/golden-host
GOLDEN_HOST_CFLAGS := $(CSTD) $(CWARN) -O2 -g -fsanitize=undefined,address -fno-sanitize-recover=all

SIZE_JSON := $(BUILD)/size.json

.PHONY: arm-toolchain arm-check arm-test-images

# Order-only prerequisite of every Arm object: a missing compiler gets a clear message.
arm-toolchain:
	@command -v $(ARM_CC) >/dev/null 2>&1 || { \
	    echo "error: $(ARM_CC) not found; install it with" >&2; \
	    echo "  apt-get install -y --no-install-recommends gcc-arm-none-eabi libnewlib-arm-none-eabi" >&2; \
	    exit 1; }

$(ARM_DIR)/core/%.o: firmware/core/%.c $(CORE_HDR) | arm-toolchain
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_CFLAGS) -c $< -o $@

$(ARM_DIR)/tests/%.o: $(ARM_TEST_DIR)/%.c $(wildcard $(ARM_TEST_DIR)/*.h) tests/c/xorshift32.h $(CORE_HDR) | arm-toolchain
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_CFLAGS) -Ifirmware/core -c $< -o $@

$(ARM_DIR)/app/%.o: %.c $(CORE_HDR) $(wildcard firmware/app/*.h firmware/hal/*.h) | arm-toolchain
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_CFLAGS) -Ifirmware -Ifirmware/app -Ifirmware/core -Ifirmware/ports/native -c $< -o $@

$(ARM_LIB): $(ARM_OBJ)
	rm -f $@
	$(ARM_AR) rcs $@ $^

arm: $(ARM_LIB) $(ARM_APP_OBJ)

# The integer-only proof on its own; tests/test_arm.py runs it as well.
arm-check: $(ARM_LIB) $(ARM_APP_OBJ)
	$(PYTHON) firmware/tools/check_integer_only.py --objdump $(ARM_OBJDUMP) $(ARM_OBJ)
	$(PYTHON) firmware/tools/check_integer_only.py --objdump $(ARM_OBJDUMP) \
	    --roots app_tick --boundary hal_ $(ARM_OBJ) $(ARM_APP_OBJ)

$(ARM_GOLDEN_ELF): $(ARM_DIR)/tests/golden.o $(ARM_DIR)/tests/golden_target.o $(ARM_RUNTIME_OBJ) $(ARM_LIB) $(ARM_LDSCRIPT)
	$(ARM_CC) $(ARM_LDFLAGS) $(filter %.o %.a,$^) -o $@

$(ARM_BENCH_ELF): $(ARM_DIR)/tests/bench.o $(ARM_RUNTIME_OBJ) $(ARM_LIB) $(ARM_LDSCRIPT)
	$(ARM_CC) $(ARM_LDFLAGS) $(filter %.o %.a,$^) -o $@

$(GOLDEN_HOST): $(ARM_TEST_DIR)/golden.c $(ARM_TEST_DIR)/golden_host.c $(ARM_TEST_DIR)/golden.h tests/c/xorshift32.h $(CORE_SRC) $(CORE_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(GOLDEN_HOST_CFLAGS) -Ifirmware/core $(filter %.c,$^) -o $@

arm-test-images: $(ARM_GOLDEN_ELF) $(ARM_BENCH_ELF) $(GOLDEN_HOST)

# The core's cost, then the longest interrupt lock the app's poll holds on the board image.
size: $(ARM_LIB) $(ARM_BENCH_ELF) $(BUILD)/stm32f4/smactl.elf $(VENV)/.installed
	$(VPY) firmware/tools/size.py --prefix $(ARM_PREFIX) --lib-dir $(ARM_DIR)/core \
	    --bench $(ARM_BENCH_ELF) --image $(BUILD)/stm32f4/smactl.elf --out $(SIZE_JSON)
	PYTHONPATH=firmware/tools $(VPY) firmware/tools/lock_hold.py --out $(BUILD)/lock.json
