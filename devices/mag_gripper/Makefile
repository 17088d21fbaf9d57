# Mag-Gripper: the ATmega328P firmware (avr-gcc) and its simavr harness (gcc + libsimavr).
#   make BUILD=dir            both, into dir (default: ../../build/mag_gripper, git-ignored)
#   make BUILD=dir firmware   the firmware's ELF and HEX only (to flash: avrdude -p m328p -c arduino -U flash:w:mag_gripper.hex)
HERE := $(dir $(abspath $(lastword $(MAKEFILE_LIST))))
BUILD ?= $(HERE)../../build/mag_gripper
MCU := atmega328p
F_CPU := 16000000UL
AVR_CC ?= avr-gcc
AVR_OBJCOPY ?= avr-objcopy
AVR_CFLAGS := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu11 -Wall -Wextra -Werror -ffunction-sections -fdata-sections
AVR_LDFLAGS := -mmcu=$(MCU) -Wl,--gc-sections
CC ?= cc
PKG_CONFIG ?= pkg-config
SIM_CFLAGS := -O2 -Wall -Wextra -Werror $(shell $(PKG_CONFIG) --cflags simavr libelf 2>/dev/null)
SIM_LIBS := $(shell $(PKG_CONFIG) --libs simavr libelf 2>/dev/null) -lutil -lm

FW_SRC := $(HERE)firmware/main.c $(HERE)firmware/link.c
FW_HDR := $(HERE)firmware/link.h

.PHONY: all firmware harness hostlink clean
all: firmware harness hostlink
firmware: $(BUILD)/mag_gripper.elf $(BUILD)/mag_gripper.hex
harness: $(BUILD)/mag_gripper_sim
# the firmware's frame parser built for the host, so that the tests can fuzz the C itself (ctypes)
hostlink: $(BUILD)/liblink_host.so

$(BUILD)/mag_gripper.elf: $(FW_SRC) $(FW_HDR)
	@mkdir -p $(BUILD)
	$(AVR_CC) $(AVR_CFLAGS) $(AVR_LDFLAGS) -o $@ $(FW_SRC)

$(BUILD)/mag_gripper.hex: $(BUILD)/mag_gripper.elf
	$(AVR_OBJCOPY) -O ihex -R .eeprom $< $@

$(BUILD)/mag_gripper_sim: $(HERE)sim/harness.c
	@mkdir -p $(BUILD)
	$(CC) $(SIM_CFLAGS) -o $@ $< $(SIM_LIBS)

$(BUILD)/liblink_host.so: $(HERE)firmware/link.c $(FW_HDR)
	@mkdir -p $(BUILD)
	$(CC) -O1 -g -Wall -Wextra -Werror -fPIC -shared -fstack-protector-strong -o $@ $(HERE)firmware/link.c

clean:
	rm -f $(BUILD)/mag_gripper.elf $(BUILD)/mag_gripper.hex $(BUILD)/mag_gripper_sim $(BUILD)/liblink_host.so
