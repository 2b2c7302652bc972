/* C ABI of the host build of the iajr firmware core (libiajr_fw.so), for the emulated Due and
 * the tests (Python ctypes: src/iajr_hw_bridge/iajr_hw_bridge/firmware_core.py).
 *
 * One iajr_fw is the firmware core (iajr::Firmware) running on a simulated HAL: feed it the
 * bytes the host sends, read the bytes it answers, set its sensor inputs, read the PWM it
 * commands, and advance its clock (which runs loop() at the period you choose). Not thread-safe:
 * use one iajr_fw from one thread at a time. Times are microseconds.
 */
#ifndef IAJR_FW_C_H
#define IAJR_FW_C_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define IAJR_FW_ABI_VERSION 1u

#if defined(__GNUC__)
#define IAJR_FW_API __attribute__((visibility("default")))
#else
#define IAJR_FW_API
#endif

typedef struct iajr_fw iajr_fw;

typedef struct iajr_fw_config {
  uint32_t sensor_period_us;
  uint32_t cmd_timeout_us;
  uint32_t link_timeout_us;
  uint32_t hello_period_us;
  uint32_t warning_period_us;
  uint32_t contact_debounce_us;
  uint32_t rc_timeout_us;
  uint32_t low_battery_delay_us;
  uint32_t driver_fault_filter_us;
  uint16_t counts_per_rev;
  uint16_t low_battery_mv;
  uint16_t battery_recover_mv;
  uint16_t rc_min_us;
  uint16_t rc_max_us;
  uint8_t rc_channel_mask;
  char name[8];
} iajr_fw_config;

typedef struct iajr_fw_status {
  uint8_t state; /* 0 waiting for a host HELLO, 1 linked */
  uint8_t peer_version;
  int16_t duty_cp;
  uint16_t flags; /* SENSOR flags */
  uint16_t last_cmd_seq;
  uint32_t sessions;
  uint32_t rx_good;
  uint32_t rx_crc_errors;
  uint32_t rx_too_long;
  uint32_t rx_wrong_version;
  uint32_t rx_nacked;
  uint32_t host_seq_drops;
  uint32_t tx_frames;
  uint32_t tx_dropped;
  uint32_t cmd_accepted;
  uint32_t cmd_refused;
  uint32_t cmd_clamped;
  uint32_t watchdog_trips;
  uint32_t link_losses;
  uint32_t low_battery_trips;
  uint32_t driver_fault_trips;
  uint32_t encoder_corrections;
  int32_t last_encoder_correction;
  uint32_t faults_sent;
} iajr_fw_status;

IAJR_FW_API uint32_t iajr_fw_abi_version(void);
IAJR_FW_API uint8_t iajr_fw_protocol_version(void);
IAJR_FW_API void iajr_fw_firmware_version(uint8_t out[3]);
IAJR_FW_API size_t iajr_fw_sizeof_config(void);
IAJR_FW_API size_t iajr_fw_sizeof_status(void);
IAJR_FW_API void iajr_fw_default_config(iajr_fw_config* out);

/* cfg NULL = defaults. Runs the firmware's begin() at start_time_us (it sends 0x00 + HELLO). */
IAJR_FW_API iajr_fw* iajr_fw_create(const iajr_fw_config* cfg, uint64_t start_time_us, uint8_t reset_cause);
IAJR_FW_API void iajr_fw_destroy(iajr_fw* fw);

/* Host -> device bytes, into a 4096-byte receive buffer; returns how many were accepted. */
IAJR_FW_API size_t iajr_fw_feed(iajr_fw* fw, const uint8_t* data, size_t len);
/* Device -> host bytes: moves up to cap bytes out of the transmit buffer. */
IAJR_FW_API size_t iajr_fw_read(iajr_fw* fw, uint8_t* out, size_t cap);
IAJR_FW_API size_t iajr_fw_pending_output(const iajr_fw* fw);
/* Transmit buffer size seen by the core (default 4096, max 65536): emulate a small UART buffer. */
IAJR_FW_API void iajr_fw_set_tx_capacity(iajr_fw* fw, size_t cap);

/* One loop() iteration at the current time. */
IAJR_FW_API void iajr_fw_step(iajr_fw* fw);
/* Advance the clock by dt_us, running loop() every loop_period_us (0: once, at the end). */
IAJR_FW_API void iajr_fw_advance(iajr_fw* fw, uint32_t dt_us, uint32_t loop_period_us);
IAJR_FW_API uint64_t iajr_fw_now_us(const iajr_fw* fw);

/* Sensor inputs (the HAL's view; see firmware/core/iajr_hal.h). */
IAJR_FW_API void iajr_fw_set_encoder(iajr_fw* fw, int32_t position, uint32_t index_count, int32_t index_position);
IAJR_FW_API void iajr_fw_set_ir_adc(iajr_fw* fw, uint16_t adc);
IAJR_FW_API void iajr_fw_set_battery_mv(iajr_fw* fw, uint16_t mv);
IAJR_FW_API void iajr_fw_set_contact(iajr_fw* fw, int closed);
/* widths_us: 6 channels (NULL keeps the last); transmitting 0 stops the pulses (RC lost). */
IAJR_FW_API void iajr_fw_set_rc(iajr_fw* fw, const uint16_t* widths_us, int transmitting);
IAJR_FW_API void iajr_fw_set_driver_fault(iajr_fw* fw, int fault);

/* Output the core commands, signed, in 0.01 % (-10000..10000): PWM magnitude + direction pin. */
IAJR_FW_API int32_t iajr_fw_motor_duty_cp(const iajr_fw* fw);
IAJR_FW_API uint32_t iajr_fw_motor_writes(const iajr_fw* fw);
IAJR_FW_API uint32_t iajr_fw_watchdog_kicks(const iajr_fw* fw);
IAJR_FW_API void iajr_fw_get_status(const iajr_fw* fw, iajr_fw_status* out);

#ifdef __cplusplus
}
#endif

#endif
