# iajr firmware: host tests, host library of the portable core (for the emulated Due) and a
# Cortex-M3 build of the core. Products go to firmware/build/ (git-ignored).
#
#   make test      build and run the host unit tests (g++), with the shared test vectors
#   make host-lib  build/host/libiajr_fw.so: the core + a simulated HAL behind a C ABI
#   make arm       compile the core with arm-none-eabi-g++ for the Due's Cortex-M3 and link a
#                  check image (skipped with a message when the toolchain is absent)
#   make all       all three;   make clean
#
# The Arduino sketch itself (iajr_due/) is built by the Arduino IDE or arduino-cli, see README.md.

CXX      ?= g++
ARM_CXX  ?= arm-none-eabi-g++
ARM_CC   ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
ARM_NM   ?= arm-none-eabi-nm

BUILD    := build
CORE_SRC := $(wildcard core/*.cpp)
CORE_HDR := $(wildcard core/*.h)
HOST_HDR := $(wildcard host/*.h)
TEST_SRC := test/test_main.cpp test/test_codec.cpp test/test_firmware.cpp
TEST_HDR := $(wildcard test/*.h)
VECTORS  := $(abspath ../test/vectors/protocol_vectors.json)

# The Arduino SAM core compiles libraries as gnu++11: the core must stay C++11.
STD       := -std=c++11
WARN_CORE := -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Werror
WARN_TEST := -Wall -Wextra -Werror
SANITIZE  ?= -fsanitize=address,undefined -fno-omit-frame-pointer
ARM_FLAGS := -mcpu=cortex-m3 -mthumb -Os -fno-exceptions -fno-rtti -ffunction-sections -fdata-sections

.PHONY: all test host-lib arm clean
all: test host-lib arm

# ------------------------------------------------------------------ host tests
$(BUILD)/host/iajr_core_tests: $(CORE_SRC) $(CORE_HDR) $(HOST_HDR) $(TEST_SRC) $(TEST_HDR) | $(BUILD)/host
	$(CXX) $(STD) $(WARN_TEST) -O1 -g $(SANITIZE) -Icore -Ihost -Itest \
	  -DIAJR_VECTORS_PATH='"$(VECTORS)"' $(TEST_SRC) $(CORE_SRC) -o $@

test: $(BUILD)/host/iajr_core_tests
	$< $(VECTORS)

# ------------------------------------------------------------------ host library (C ABI)
$(BUILD)/host/libiajr_fw.so: $(CORE_SRC) $(CORE_HDR) $(HOST_HDR) host/iajr_fw_c.cpp | $(BUILD)/host
	$(CXX) $(STD) $(WARN_CORE) -Wno-conversion -O2 -fPIC -fvisibility=hidden -shared -Icore -Ihost \
	  host/iajr_fw_c.cpp $(CORE_SRC) -o $@.tmp && mv $@.tmp $@

host-lib: $(BUILD)/host/libiajr_fw.so

# ------------------------------------------------------------------ Cortex-M3
ARM_OBJ := $(patsubst core/%.cpp,$(BUILD)/arm/%.o,$(CORE_SRC))
HAVE_ARM := $(shell command -v $(ARM_CXX) >/dev/null 2>&1 && echo yes)

ifeq ($(HAVE_ARM),yes)
$(BUILD)/arm/%.o: core/%.cpp $(CORE_HDR) | $(BUILD)/arm
	$(ARM_CXX) $(ARM_FLAGS) $(STD) $(WARN_CORE) -Icore -c $< -o $@

# Linked with the C driver: no libstdc++ needed (Debian packages it apart from the compiler).
$(BUILD)/arm/link_check.o: test/arm_link_check.cpp $(CORE_HDR) | $(BUILD)/arm
	$(ARM_CXX) $(ARM_FLAGS) $(STD) $(WARN_CORE) -Icore -c $< -o $@

$(BUILD)/arm/link_check.elf: $(ARM_OBJ) $(BUILD)/arm/link_check.o
	$(ARM_CC) -mcpu=cortex-m3 -mthumb --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections \
	  $(BUILD)/arm/link_check.o $(ARM_OBJ) -o $@

arm: $(ARM_OBJ) $(BUILD)/arm/link_check.elf
	@echo "Cortex-M3 objects of the portable core (-Os):"
	@$(ARM_SIZE) -t $(ARM_OBJ)
	@if $(ARM_NM) $(BUILD)/arm/link_check.elf | grep -Eq ' (malloc|_malloc_r|_Znwj|_Znaj|__cxa_allocate_exception)$$'; then \
	  echo "ERROR: the linked core pulls in heap or exception support"; exit 1; \
	else echo "link check: no malloc, operator new or exception support in the image"; fi
else
arm:
	@echo "SKIPPED: $(ARM_CXX) not found; the Cortex-M3 build of the core needs Debian's gcc-arm-none-eabi"
	@echo "         (sudo apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi; scripts/setup does this)."
endif

$(BUILD)/host $(BUILD)/arm:
	mkdir -p $@

clean:
	rm -rf $(BUILD)
