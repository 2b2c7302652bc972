// Umbrella header of the iajr firmware core (an Arduino library: firmware/core).
#ifndef IAJR_CORE_H
#define IAJR_CORE_H

#include "iajr_cobs.h"
#include "iajr_config.h"
#include "iajr_crc16.h"
#include "iajr_firmware.h"
#include "iajr_hal.h"
#include "iajr_protocol.h"

#endif
