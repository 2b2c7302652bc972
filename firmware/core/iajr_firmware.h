// The firmware's logic, independent of the board: protocol state machine (HELLO handshake,
// sessions, heartbeat echo), PWM command validation (NaN/inf refused, clamp to +/-100 %), the
// 100 ms command watchdog, fault detection and reporting, sensor sampling at 100 Hz and the
// encoder's index re-referencing. See docs/protocol.md sections 5-7.
//
// Use: construct with a Hal and a Config, call begin() once at the end of setup(), then step()
// from loop() as often as possible (every <= 1 ms; the Due's loop runs far faster).
// No heap, no exceptions, no RTTI; all buffers are members.
#ifndef IAJR_FIRMWARE_H
#define IAJR_FIRMWARE_H

#include <stddef.h>
#include <stdint.h>

#include "iajr_config.h"
#include "iajr_hal.h"
#include "iajr_protocol.h"

namespace iajr {

class Firmware {
 public:
  enum State { kWaiting = 0, kLinked = 1 };

  // Counters for diagnostics and the host tests (the C ABI exposes the same fields).
  struct Status {
    uint8_t state;
    uint8_t peer_version;        // protocol version of the last host HELLO (0 = none yet)
    int16_t duty_cp;             // duty at the output [0.01 %]
    uint16_t flags;              // the SENSOR frame's flags, as of now
    uint16_t last_cmd_seq;
    uint32_t sessions;           // HELLO handshakes accepted
    uint32_t rx_good;            // valid frames received
    uint32_t rx_crc_errors;      // cobs_error + too_short + bad_crc
    uint32_t rx_too_long;
    uint32_t rx_wrong_version;
    uint32_t rx_nacked;          // CRC-valid but refused (unknown type, bad length, direction)
    uint32_t host_seq_drops;     // host frames missing by sequence number
    uint32_t tx_frames;
    uint32_t tx_dropped;         // frames not sent because the TX buffer was full
    uint32_t cmd_accepted;
    uint32_t cmd_refused;
    uint32_t cmd_clamped;
    uint32_t watchdog_trips;
    uint32_t link_losses;
    uint32_t low_battery_trips;
    uint32_t driver_fault_trips;
    uint32_t encoder_corrections;  // index pulses that moved the reference
    int32_t last_encoder_correction;
    uint32_t faults_sent;
  };

  Firmware(Hal& hal, const Config& config);

  void begin();
  void step();

  void get_status(Status* out) const;
  State state() const { return state_; }
  int16_t duty_cp() const { return duty_cp_; }

  // Pure helpers, public for the tests.
  static bool duty_is_finite(uint32_t bits) { return (bits & 0x7F800000u) != 0x7F800000u; }
  // round-half-away-from-zero of the single-precision product duty x 100, |duty| <= 100.
  static int16_t to_centi_percent(float duty);
  static void split_count(int32_t relative, uint16_t cpr, uint16_t* count, int32_t* revs);
  static int32_t centered_mod(int32_t d, uint16_t n);  // in [-n/2, n/2)

 private:
  struct Report {
    bool pending;
    bool ever_sent;
    uint8_t flags;
    uint16_t occurrences;
    uint32_t detail;
    uint32_t last_sent_us;
  };

  void process_rx(uint32_t now);
  void handle_frame(const Frame& f, uint32_t now);
  void handle_bad(Verdict v, const Frame& f, uint32_t now);
  void handle_hello(const Frame& f, uint32_t now);
  void handle_heartbeat(const Frame& f, uint32_t now);
  void handle_pwm(const Frame& f, uint32_t now);
  void refuse(const Frame& f, uint8_t reason);
  void start_session(uint32_t now);
  void end_session(uint32_t now);
  void check_timeouts(uint32_t now);
  void check_driver(uint32_t now);
  void update_contact(uint32_t now);
  void sample_sensors(uint32_t now);
  void update_encoder(const EncoderRaw& e);
  void check_battery(uint32_t now);
  void check_rc(const RcRaw& rc);
  void check_counters();
  void flush_reports(uint32_t now);
  void flush_one(uint8_t code, uint32_t now);
  static bool rate_limited(uint8_t code);
  void send_sensor(uint32_t now);
  void send_hello(uint8_t flags);
  bool send(uint8_t type, const uint8_t* body, size_t len);
  void report(uint8_t code, uint32_t detail, uint8_t flags);
  void stop_motor();
  void apply_output();
  uint16_t flags() const;

  Hal& hal_;
  Config cfg_;
  StreamDecoder dec_;
  Frame frame_;
  State state_;
  uint32_t now_;  // time of the current step()
  uint16_t tx_seq_;
  uint8_t peer_version_;

  uint32_t last_host_us_;
  uint32_t last_cmd_us_;
  uint32_t next_sensor_us_;
  uint32_t next_hello_us_;
  uint32_t last_refusal_us_;
  bool refusal_sent_;
  bool host_seq_valid_;
  uint16_t host_seq_expected_;

  int16_t duty_cp_;
  bool motor_active_;
  bool cmd_seen_;
  bool watchdog_tripped_;
  bool clamped_;
  uint16_t last_cmd_seq_;
  int16_t written_cp_;
  bool written_valid_;

  int32_t enc_ref_;
  uint32_t enc_index_count_;
  bool index_seen_;
  uint16_t count_;
  int32_t revs_;
  uint16_t ir_;
  uint16_t batt_;
  uint16_t rc_us_[kRcChannels];
  bool rc_lost_;
  bool rc_evaluated_;

  bool contact_;
  bool contact_raw_;
  uint32_t contact_change_us_;

  bool batt_low_pending_;
  uint32_t batt_low_since_;
  bool low_batt_latched_;
  bool drv_pending_;
  uint32_t drv_since_;
  bool drv_latched_;
  bool drv_now_;

  Report reports_[kFaultCodeCount];
  uint32_t reported_crc_;
  uint32_t reported_too_long_;
  uint32_t reported_tx_dropped_;
  Status st_;
};

}  // namespace iajr

#endif
