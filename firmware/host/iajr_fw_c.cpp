// C ABI of the host build of the firmware core (see iajr_fw_c.h).
#include "iajr_fw_c.h"

#include <new>
#include <string.h>

#include "iajr_firmware.h"
#include "sim_hal.h"

struct iajr_fw {
  iajr::SimHal hal;
  iajr::Firmware firmware;
  iajr_fw(const iajr::Config& cfg) : hal(), firmware(hal, cfg) {}
};

namespace {

iajr::Config to_config(const iajr_fw_config* c) {
  iajr::Config k = iajr::default_config();
  if (!c) return k;
  k.sensor_period_us = c->sensor_period_us;
  k.cmd_timeout_us = c->cmd_timeout_us;
  k.link_timeout_us = c->link_timeout_us;
  k.hello_period_us = c->hello_period_us;
  k.warning_period_us = c->warning_period_us;
  k.contact_debounce_us = c->contact_debounce_us;
  k.rc_timeout_us = c->rc_timeout_us;
  k.low_battery_delay_us = c->low_battery_delay_us;
  k.driver_fault_filter_us = c->driver_fault_filter_us;
  k.counts_per_rev = c->counts_per_rev;
  k.low_battery_mv = c->low_battery_mv;
  k.battery_recover_mv = c->battery_recover_mv;
  k.rc_min_us = c->rc_min_us;
  k.rc_max_us = c->rc_max_us;
  k.rc_channel_mask = c->rc_channel_mask;
  memcpy(k.name, c->name, sizeof k.name);
  return k;
}

}  // namespace

extern "C" {

uint32_t iajr_fw_abi_version(void) { return IAJR_FW_ABI_VERSION; }
uint8_t iajr_fw_protocol_version(void) { return iajr::kProtocolVersion; }
void iajr_fw_firmware_version(uint8_t out[3]) {
  out[0] = iajr::kFirmwareVersionMajor;
  out[1] = iajr::kFirmwareVersionMinor;
  out[2] = iajr::kFirmwareVersionPatch;
}
size_t iajr_fw_sizeof_config(void) { return sizeof(iajr_fw_config); }
size_t iajr_fw_sizeof_status(void) { return sizeof(iajr_fw_status); }

void iajr_fw_default_config(iajr_fw_config* out) {
  const iajr::Config k = iajr::default_config();
  memset(out, 0, sizeof *out);
  out->sensor_period_us = k.sensor_period_us;
  out->cmd_timeout_us = k.cmd_timeout_us;
  out->link_timeout_us = k.link_timeout_us;
  out->hello_period_us = k.hello_period_us;
  out->warning_period_us = k.warning_period_us;
  out->contact_debounce_us = k.contact_debounce_us;
  out->rc_timeout_us = k.rc_timeout_us;
  out->low_battery_delay_us = k.low_battery_delay_us;
  out->driver_fault_filter_us = k.driver_fault_filter_us;
  out->counts_per_rev = k.counts_per_rev;
  out->low_battery_mv = k.low_battery_mv;
  out->battery_recover_mv = k.battery_recover_mv;
  out->rc_min_us = k.rc_min_us;
  out->rc_max_us = k.rc_max_us;
  out->rc_channel_mask = k.rc_channel_mask;
  memcpy(out->name, k.name, sizeof out->name);
}

iajr_fw* iajr_fw_create(const iajr_fw_config* cfg, uint64_t start_time_us, uint8_t reset_cause) {
  iajr_fw* fw = new (std::nothrow) iajr_fw(to_config(cfg));
  if (!fw) return 0;
  fw->hal.now_us = start_time_us;
  fw->hal.cause = reset_cause;
  fw->firmware.begin();
  return fw;
}

void iajr_fw_destroy(iajr_fw* fw) { delete fw; }

size_t iajr_fw_feed(iajr_fw* fw, const uint8_t* data, size_t len) { return fw->hal.feed(data, len); }
size_t iajr_fw_read(iajr_fw* fw, uint8_t* out, size_t cap) { return fw->hal.take_output(out, cap); }
size_t iajr_fw_pending_output(const iajr_fw* fw) { return fw->hal.pending_output(); }
void iajr_fw_set_tx_capacity(iajr_fw* fw, size_t cap) { fw->hal.set_tx_capacity(cap); }

void iajr_fw_step(iajr_fw* fw) { fw->firmware.step(); }

void iajr_fw_advance(iajr_fw* fw, uint32_t dt_us, uint32_t loop_period_us) {
  if (loop_period_us == 0) {
    fw->hal.now_us += dt_us;
    fw->firmware.step();
    return;
  }
  uint32_t remaining = dt_us;
  while (remaining > 0) {
    const uint32_t d = remaining < loop_period_us ? remaining : loop_period_us;
    fw->hal.now_us += d;
    remaining -= d;
    fw->firmware.step();
  }
}

uint64_t iajr_fw_now_us(const iajr_fw* fw) { return fw->hal.now_us; }

void iajr_fw_set_encoder(iajr_fw* fw, int32_t position, uint32_t index_count, int32_t index_position) {
  fw->hal.enc.position = position;
  fw->hal.enc.index_count = index_count;
  fw->hal.enc.index_position = index_position;
}
void iajr_fw_set_ir_adc(iajr_fw* fw, uint16_t adc) { fw->hal.ir_adc = adc; }
void iajr_fw_set_battery_mv(iajr_fw* fw, uint16_t mv) { fw->hal.battery_mv = mv; }
void iajr_fw_set_contact(iajr_fw* fw, int closed) { fw->hal.contact = closed != 0; }
void iajr_fw_set_rc(iajr_fw* fw, const uint16_t* widths_us, int transmitting) {
  fw->hal.set_rc(widths_us, transmitting != 0);
}
void iajr_fw_set_driver_fault(iajr_fw* fw, int fault) { fw->hal.driver_fault = fault != 0; }

int32_t iajr_fw_motor_duty_cp(const iajr_fw* fw) { return fw->hal.motor_duty_cp(); }
uint32_t iajr_fw_motor_writes(const iajr_fw* fw) { return fw->hal.motor_writes; }
uint32_t iajr_fw_watchdog_kicks(const iajr_fw* fw) { return fw->hal.watchdog_kicks; }

void iajr_fw_get_status(const iajr_fw* fw, iajr_fw_status* out) {
  iajr::Firmware::Status s;
  fw->firmware.get_status(&s);
  out->state = s.state;
  out->peer_version = s.peer_version;
  out->duty_cp = s.duty_cp;
  out->flags = s.flags;
  out->last_cmd_seq = s.last_cmd_seq;
  out->sessions = s.sessions;
  out->rx_good = s.rx_good;
  out->rx_crc_errors = s.rx_crc_errors;
  out->rx_too_long = s.rx_too_long;
  out->rx_wrong_version = s.rx_wrong_version;
  out->rx_nacked = s.rx_nacked;
  out->host_seq_drops = s.host_seq_drops;
  out->tx_frames = s.tx_frames;
  out->tx_dropped = s.tx_dropped;
  out->cmd_accepted = s.cmd_accepted;
  out->cmd_refused = s.cmd_refused;
  out->cmd_clamped = s.cmd_clamped;
  out->watchdog_trips = s.watchdog_trips;
  out->link_losses = s.link_losses;
  out->low_battery_trips = s.low_battery_trips;
  out->driver_fault_trips = s.driver_fault_trips;
  out->encoder_corrections = s.encoder_corrections;
  out->last_encoder_correction = s.last_encoder_correction;
  out->faults_sent = s.faults_sent;
}

}  // extern "C"
