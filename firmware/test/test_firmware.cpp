// Behaviour of the firmware core (iajr::Firmware) on the simulated HAL: handshake, streaming,
// PWM command handling (shared vectors), the 100 ms command watchdog, faults, sensors.
#include <math.h>
#include <stdio.h>

#include "mini_test.h"
#include "test_support.h"

using iajr::Firmware;
using mini_json::Value;

namespace {

iajr::SensorFrame sensor(const iajr::Frame& f) {
  iajr::SensorFrame s;
  memset(&s, 0, sizeof s);
  iajr::unpack(f.body, f.body_len, &s);
  return s;
}

iajr::Hello hello(const iajr::Frame& f) {
  iajr::Hello h;
  memset(&h, 0, sizeof h);
  iajr::unpack(f.body, f.body_len, &h);
  return h;
}

}  // namespace

// ------------------------------------------------------------------ pure helpers
TEST(to_centi_percent_rounds_half_away_from_zero) {
  CHECK_EQ(Firmware::to_centi_percent(0.0f), 0);
  CHECK_EQ(Firmware::to_centi_percent(-0.0f), 0);
  CHECK_EQ(Firmware::to_centi_percent(0.125f), 13);
  CHECK_EQ(Firmware::to_centi_percent(-0.125f), -13);
  CHECK_EQ(Firmware::to_centi_percent(0.1875f), 19);
  CHECK_EQ(Firmware::to_centi_percent(0.1f), 10);
  CHECK_EQ(Firmware::to_centi_percent(100.0f), 10000);
  CHECK_EQ(Firmware::to_centi_percent(-100.0f), -10000);
  CHECK_EQ(Firmware::to_centi_percent(33.333f), 3333);
  CHECK_EQ(Firmware::to_centi_percent(0.0049f), 0);
  CHECK_EQ(Firmware::to_centi_percent(0.0051f), 1);
  CHECK_EQ(Firmware::to_centi_percent(-99.994f), -9999);
  CHECK_EQ(Firmware::to_centi_percent(-99.996f), -10000);
}

TEST(split_count_is_floor_division) {
  uint16_t c;
  int32_t r;
  Firmware::split_count(0, 4096, &c, &r);
  CHECK(c == 0 && r == 0);
  Firmware::split_count(4095, 4096, &c, &r);
  CHECK(c == 4095 && r == 0);
  Firmware::split_count(4096, 4096, &c, &r);
  CHECK(c == 0 && r == 1);
  Firmware::split_count(-1, 4096, &c, &r);
  CHECK(c == 4095 && r == -1);
  Firmware::split_count(-4096, 4096, &c, &r);
  CHECK(c == 0 && r == -1);
  Firmware::split_count(-4097, 4096, &c, &r);
  CHECK(c == 4095 && r == -2);
}

TEST(centered_mod_range) {
  CHECK_EQ(Firmware::centered_mod(0, 4096), 0);
  CHECK_EQ(Firmware::centered_mod(3, 4096), 3);
  CHECK_EQ(Firmware::centered_mod(4093, 4096), -3);
  CHECK_EQ(Firmware::centered_mod(-3, 4096), -3);
  CHECK_EQ(Firmware::centered_mod(8195, 4096), 3);
  CHECK_EQ(Firmware::centered_mod(2048, 4096), -2048);
}

// ------------------------------------------------------------------ handshake and streaming
TEST(boot_sends_delimiter_then_hello_announce) {
  iajr::SimHal hal;
  hal.now_us = 5;
  hal.cause = 2;
  Firmware fw(hal, iajr::default_config());
  fw.begin();
  uint8_t out[256];
  const size_t n = hal.take_output(out, sizeof out);
  CHECK(n > 2);
  CHECK_EQ(out[0], 0);  // every frame starts with a delimiter
  iajr::StreamDecoder dec;
  iajr::Frame f, first;
  int ok = 0;
  for (size_t i = 0; i < n; ++i) {
    if (dec.push(out[i], &f) == iajr::kVerdictOk && ok++ == 0) first = f;
  }
  CHECK_EQ(dec.bad(), 0u);
  CHECK(ok >= 1);  // HELLO, then the boot-time RC_LOST warning (no receiver pulses yet)
  f = first;
  CHECK_EQ(f.type, iajr::kMsgHello);
  const iajr::Hello h = hello(f);
  CHECK_EQ(h.role, iajr::kRoleDevice);
  CHECK_EQ(h.flags, 0);
  CHECK_EQ(h.reset_cause, 2);
  CHECK_EQ(h.counts_per_rev, 4096);
  CHECK_EQ(h.sensor_period_us, 10000);
  CHECK_EQ(h.cmd_timeout_ms, 100);
  CHECK(memcmp(h.name, "iajr-due", 8) == 0);
  CHECK_EQ(hal.motor_mag, 0);
  CHECK(hal.motor_writes >= 1);
}

TEST(waiting_device_announces_every_500ms_and_streams_nothing) {
  Rig rig;
  rig.advance(2000000);
  CHECK_EQ(rig.count(iajr::kMsgHello), 5u);  // at boot, then 0.5, 1.0, 1.5, 2.0 s
  CHECK_EQ(rig.count(iajr::kMsgSensor), 0u);
  CHECK_EQ(rig.fw.state(), Firmware::kWaiting);
}

TEST(handshake_replies_and_streams_at_100hz) {
  Rig rig;
  rig.handshake();
  CHECK_EQ(rig.fw.state(), Firmware::kLinked);
  const std::vector<iajr::Frame> hellos = rig.of_type(iajr::kMsgHello);
  CHECK_EQ(hellos.size(), 2u);
  CHECK_EQ(hello(hellos.back()).flags, iajr::kHelloReply);
  // keep the link alive with heartbeats, count SENSOR frames over exactly 1 s
  const size_t before = rig.count(iajr::kMsgSensor);
  for (int i = 0; i < 10; ++i) {
    iajr::Heartbeat hb = {0, 0, 0, 0};
    uint8_t body[iajr::kHeartbeatLen];
    rig.send(iajr::kMsgHeartbeat, body, iajr::pack(hb, body));
    rig.advance(100000, 250);
  }
  const std::vector<iajr::Frame> s = rig.of_type(iajr::kMsgSensor);
  CHECK_EQ(s.size() - before, 100u);
  for (size_t i = 1; i < s.size(); ++i) CHECK_EQ(sensor(s[i]).t_us - sensor(s[i - 1]).t_us, 10000u);
  // sequence numbers of the device are consecutive
  for (size_t i = 1; i < rig.frames.size(); ++i)
    CHECK_EQ(static_cast<uint16_t>(rig.frames[i].seq - rig.frames[i - 1].seq), 1);
}

TEST(host_hello_from_a_device_role_is_refused) {
  Rig rig;
  rig.send_hello(iajr::kProtocolVersion, iajr::kRoleDevice);
  rig.step();
  CHECK_EQ(rig.fw.state(), Firmware::kWaiting);
  CHECK_EQ(rig.nacks().size(), 1u);
  CHECK_EQ(rig.nacks()[0].reason, iajr::kNackWrongDirection);
}

TEST(heartbeat_is_echoed_with_the_host_timestamp) {
  Rig rig;
  rig.handshake();
  iajr::Heartbeat hb = {0xDEADBEEFu, 0, 0, 0};
  uint8_t body[iajr::kHeartbeatLen];
  rig.send(iajr::kMsgHeartbeat, body, iajr::pack(hb, body));
  rig.step();
  const std::vector<iajr::Frame> e = rig.of_type(iajr::kMsgHeartbeat);
  CHECK_EQ(e.size(), 1u);
  iajr::Heartbeat echo;
  CHECK(iajr::unpack(e[0].body, e[0].body_len, &echo));
  CHECK_EQ(echo.flags, iajr::kHeartbeatEcho);
  CHECK_EQ(echo.echo_t_us, 0xDEADBEEFu);
  CHECK_EQ(echo.t_us, static_cast<uint32_t>(rig.hal.now_us));
  CHECK_EQ(echo.echo_hold_us, 0u);
}

TEST(version_mismatch_hello_is_refused_naming_both_versions) {
  Rig rig;
  rig.send_hello(2);
  rig.step();
  CHECK_EQ(rig.fw.state(), Firmware::kWaiting);
  const std::vector<iajr::Frame> hellos = rig.of_type(iajr::kMsgHello);
  CHECK_EQ(hello(hellos.back()).flags, iajr::kHelloRefused);
  CHECK_EQ(hellos.back().version, iajr::kProtocolVersion);
  const std::vector<iajr::Fault> f = rig.faults(iajr::kFaultVersionMismatch);
  CHECK_EQ(f.size(), 1u);
  CHECK_EQ(f[0].detail, (2u << 8) | 1u);
  CHECK(f[0].flags & iajr::kFaultStopsMotor);
  CHECK_EQ(rig.status().peer_version, 2);
  // and a v1 command afterwards is refused: there is no session
  rig.send_pwm(50.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 0);
  CHECK_EQ(rig.nacks().back().reason, iajr::kNackNotLinked);
}

TEST(version_mismatch_ends_a_running_session_and_stops_the_motor) {
  Rig rig;
  rig.handshake();
  rig.send_pwm(40.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 4000);
  rig.send_hello(3);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 0);
  CHECK_EQ(rig.fw.state(), Firmware::kWaiting);
}

// ------------------------------------------------------------------ commands
TEST(pwm_command_vectors) {
  const Value& v = vectors()["pwm_commands"];
  CHECK(v.size() >= 15);
  for (size_t i = 0; i < v.size(); ++i) {
    Rig rig;
    rig.handshake();
    rig.send_raw(from_hex(v[i]["wire_hex"].str));
    rig.step();
    const std::string& name = v[i]["name"].str;
    iajr::Firmware::Status st = rig.status();
    if (v[i]["outcome"].str == "applied") {
      if (rig.hal.motor_duty_cp() != v[i]["duty_cp"].as_int())
        fprintf(stderr, "  %s: duty %d\n", name.c_str(), rig.hal.motor_duty_cp());
      CHECK_EQ(rig.hal.motor_duty_cp(), v[i]["duty_cp"].as_int());
      CHECK_EQ(st.cmd_accepted, 1u);
      CHECK(rig.nacks().empty());
      CHECK_EQ((st.flags & iajr::kSensorDutyClamped) != 0, v[i]["clamped"].b);
      CHECK_EQ(rig.faults(iajr::kFaultDutyClamped).size(), v[i]["clamped"].b ? 1u : 0u);
    } else {
      CHECK_EQ(rig.hal.motor_duty_cp(), 0);
      CHECK_EQ(st.cmd_accepted, 0u);
      CHECK_EQ(rig.nacks().size(), 1u);
      CHECK_EQ(v[i]["reason"].str, std::string("non_finite"));
      CHECK_EQ(rig.nacks()[0].reason, iajr::kNackNonFinite);
      CHECK_EQ(rig.faults(iajr::kFaultBadCommand).size(), 1u);
    }
  }
}

TEST(non_finite_command_stops_a_running_motor) {
  Rig rig;
  rig.handshake();
  rig.send_pwm(80.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 8000);
  rig.send_pwm(NAN);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 0);
  rig.send_pwm(-20.0f);  // a valid command resumes
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), -2000);
  CHECK(rig.hal.motor_reverse);
  CHECK_EQ(rig.hal.motor_mag, 2000);
}

TEST(command_before_handshake_is_refused) {
  Rig rig;
  rig.send_pwm(50.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 0);
  CHECK_EQ(rig.nacks().size(), 1u);
  CHECK_EQ(rig.nacks()[0].reason, iajr::kNackNotLinked);
}

TEST(stale_or_replayed_command_is_refused) {
  Rig rig;
  rig.handshake();
  rig.send_pwm(30.0f);  // seq 1
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 3000);
  rig.host_seq = 1;     // replay seq 1 with another duty
  rig.send_pwm(90.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 3000);
  CHECK_EQ(rig.nacks().back().reason, iajr::kNackStale);
  rig.host_seq = 0;     // older
  rig.send_pwm(90.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 3000);
  rig.host_seq = 5;     // newer (gap of 3 counts as host drops)
  rig.send_pwm(10.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 1000);
  CHECK_EQ(rig.status().host_seq_drops, 3u);
}

TEST(new_session_starts_at_zero_and_forgets_old_commands) {
  Rig rig;
  rig.handshake();
  rig.send_pwm(60.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 6000);
  rig.send_hello();  // host reconnected
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 0);
  CHECK_EQ(rig.status().sessions, 2u);
  iajr::SensorFrame s;
  rig.advance(10000);
  CHECK(rig.last_sensor(&s));
  CHECK_EQ(s.flags & iajr::kSensorCmdSeen, 0);
}

// ------------------------------------------------------------------ watchdog and link
TEST(watchdog_stops_the_motor_100ms_after_the_last_command) {
  Rig rig;
  rig.handshake();
  rig.send_pwm(50.0f);
  rig.step();
  const uint64_t t_cmd = rig.hal.now_us;
  CHECK_EQ(rig.hal.motor_duty_cp(), 5000);
  while (rig.hal.now_us - t_cmd < 99000) rig.advance(1000);
  CHECK_EQ(rig.hal.motor_duty_cp(), 5000);  // 99 ms: still running
  rig.advance(1000);                          // 100 ms
  CHECK_EQ(rig.hal.motor_duty_cp(), 0);
  const std::vector<iajr::Fault> f = rig.faults(iajr::kFaultWatchdogTimeout);
  CHECK_EQ(f.size(), 1u);
  CHECK(f[0].flags & iajr::kFaultStopsMotor);
  CHECK_EQ(f[0].detail, 100u);
  rig.advance(10000);
  iajr::SensorFrame s;
  CHECK(rig.last_sensor(&s));
  CHECK(s.flags & iajr::kSensorWatchdogTripped);
  CHECK_EQ(s.flags & iajr::kSensorMotorActive, 0);
  CHECK_EQ(s.duty_cp, 0);
  rig.send_pwm(25.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 2500);
}

TEST(regular_commands_keep_the_motor_running) {
  Rig rig;
  rig.handshake();
  int zero_samples = 0;
  for (int i = 0; i < 100; ++i) {  // one command every 50 ms for 5 s
    rig.send_pwm(35.0f);
    for (int k = 0; k < 50; ++k) {
      rig.advance(1000);
      zero_samples += rig.hal.motor_duty_cp() == 0;
    }
  }
  CHECK_EQ(zero_samples, 0);
  CHECK_EQ(rig.status().watchdog_trips, 0u);
  CHECK_EQ(rig.status().cmd_accepted, 100u);
}

TEST(watchdog_fault_reports_are_rate_limited_but_counted) {
  Rig rig;
  rig.handshake();
  for (int i = 0; i < 20; ++i) {  // a command every 150 ms: the watchdog trips every time
    rig.send_pwm(20.0f);
    rig.advance(150000);
  }
  CHECK_EQ(rig.status().watchdog_trips, 20u);
  std::vector<iajr::Fault> f = rig.faults(iajr::kFaultWatchdogTimeout);
  CHECK(f.size() >= 3 && f.size() <= 4);  // 3 s of trips, at most one report per second
  rig.advance(1000000);                    // the pending report goes out with the full count
  f = rig.faults(iajr::kFaultWatchdogTimeout);
  CHECK_EQ(f.back().occurrences, 20);
}

TEST(link_timeout_ends_the_session) {
  Rig rig;
  rig.handshake();
  rig.send_pwm(50.0f);
  rig.step();
  rig.advance(999000);
  CHECK_EQ(rig.fw.state(), Firmware::kLinked);
  rig.advance(1000);
  CHECK_EQ(rig.fw.state(), Firmware::kWaiting);
  CHECK_EQ(rig.faults(iajr::kFaultLinkLost).size(), 1u);
  const size_t sensors = rig.count(iajr::kMsgSensor);
  const size_t hellos = rig.count(iajr::kMsgHello);
  rig.advance(1000000);
  CHECK_EQ(rig.count(iajr::kMsgSensor), sensors);
  CHECK(rig.count(iajr::kMsgHello) >= hellos + 2);
}

// ------------------------------------------------------------------ faults
TEST(low_battery_latches_until_a_new_session_with_a_recovered_battery) {
  Rig rig;
  rig.handshake();
  rig.send_pwm(50.0f);
  rig.step();
  rig.hal.battery_mv = 8800;
  for (int i = 0; i < 8; ++i) {  // keep commanding for 400 ms: below the 500 ms delay
    rig.send_pwm(50.0f);
    rig.advance(50000);
  }
  CHECK_EQ(rig.hal.motor_duty_cp(), 5000);
  for (int i = 0; i < 4; ++i) {
    rig.send_pwm(50.0f);
    rig.advance(50000);
  }
  CHECK_EQ(rig.hal.motor_duty_cp(), 0);
  CHECK_EQ(rig.faults(iajr::kFaultLowBattery).size(), 1u);
  CHECK(rig.faults(iajr::kFaultLowBattery)[0].flags & iajr::kFaultLatched);
  CHECK_EQ(rig.nacks().back().reason, iajr::kNackFaultLatched);
  rig.hal.battery_mv = 9100;  // above the threshold, below threshold + hysteresis
  rig.advance(20000);
  rig.send_hello();
  rig.step();
  rig.send_pwm(50.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 0);  // still latched
  rig.hal.battery_mv = 12000;
  rig.advance(20000);
  rig.send_hello();
  rig.step();
  rig.send_pwm(50.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 5000);
}

TEST(short_battery_sag_does_not_trip) {
  Rig rig;
  rig.handshake();
  for (int i = 0; i < 40; ++i) {
    rig.hal.battery_mv = (i % 10 < 4) ? 8500 : 11500;  // 40 ms sags every 100 ms
    rig.send_pwm(50.0f);
    rig.advance(10000);
  }
  CHECK_EQ(rig.hal.motor_duty_cp(), 5000);
  CHECK_EQ(rig.status().low_battery_trips, 0u);
}

TEST(driver_fault_stops_and_latches) {
  Rig rig;
  rig.handshake();
  rig.send_pwm(70.0f);
  rig.step();
  rig.hal.driver_fault = true;
  rig.advance(1000);  // the 1 ms filter
  rig.advance(1000);
  CHECK_EQ(rig.hal.motor_duty_cp(), 0);
  CHECK_EQ(rig.faults(iajr::kFaultDriverFault).size(), 1u);
  rig.hal.driver_fault = false;
  rig.send_pwm(70.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 0);  // latched until a new session
  rig.send_hello();
  rig.step();
  rig.send_pwm(70.0f);
  rig.step();
  CHECK_EQ(rig.hal.motor_duty_cp(), 7000);
}

TEST(rc_lost_is_flagged_and_widths_zeroed_but_the_motor_runs) {
  Rig rig;
  const uint16_t w[6] = {1000, 1200, 1500, 1700, 2000, 1100};
  rig.hal.set_rc(w, true);
  rig.handshake();
  rig.send_pwm(10.0f);
  rig.advance(30000);
  iajr::SensorFrame s;
  CHECK(rig.last_sensor(&s));
  CHECK_EQ(s.flags & iajr::kSensorRcLost, 0);
  CHECK_EQ(s.rc_us[3], 1700);
  rig.hal.set_rc(0, false);
  rig.send_pwm(10.0f);
  rig.advance(90000);
  CHECK(rig.last_sensor(&s));
  CHECK_EQ(s.flags & iajr::kSensorRcLost, 0);  // within the 100 ms timeout
  rig.send_pwm(10.0f);
  rig.advance(40000);
  CHECK(rig.last_sensor(&s));
  CHECK(s.flags & iajr::kSensorRcLost);
  for (int i = 0; i < 6; ++i) CHECK_EQ(s.rc_us[i], 0);
  CHECK_EQ(rig.hal.motor_duty_cp(), 1000);  // RC loss is a warning, not a stop
  // boot (no receiver yet): lost; receiver on: cleared; transmitter off: lost again
  const std::vector<iajr::Fault> f = rig.faults(iajr::kFaultRcLost);
  CHECK_EQ(f.size(), 3u);
  CHECK_EQ(f[1].flags, iajr::kFaultCleared);
  CHECK_EQ(f[2].detail, 0x3Fu);
  CHECK_EQ(f[2].flags & iajr::kFaultStopsMotor, 0);
  CHECK_EQ(f[2].occurrences, 2);
}

TEST(rc_pulse_out_of_range_is_invalid) {
  Rig rig;
  const uint16_t w[6] = {1500, 1500, 3000, 1500, 500, 1500};
  rig.hal.set_rc(w, true);
  rig.handshake();
  rig.advance(20000);
  iajr::SensorFrame s;
  CHECK(rig.last_sensor(&s));
  CHECK_EQ(s.rc_us[2], 0);
  CHECK_EQ(s.rc_us[4], 0);
  CHECK_EQ(s.rc_us[0], 1500);
  CHECK(s.flags & iajr::kSensorRcLost);
}

TEST(contact_switch_is_debounced) {
  Rig rig;
  rig.handshake();
  // bounce: toggles every 500 us for 3 ms, then stays closed
  for (int i = 0; i < 6; ++i) {
    rig.hal.contact = (i % 2) == 0;
    rig.advance(500, 500);
  }
  rig.hal.contact = true;
  rig.advance(1500, 500);
  CHECK_EQ(rig.status().flags & iajr::kSensorContact, 0);  // not yet 2 ms stable
  rig.advance(1000, 500);
  CHECK(rig.status().flags & iajr::kSensorContact);
}

TEST(encoder_counts_revolutions_and_re_references_on_the_index) {
  iajr::Config cfg = iajr::default_config();
  Rig rig(cfg);
  rig.handshake();
  rig.hal.enc.position = 5000;  // before the index: relative to power-up
  rig.advance(10000);
  iajr::SensorFrame s;
  CHECK(rig.last_sensor(&s));
  CHECK_EQ(s.count, 5000 - 4096);
  CHECK_EQ(s.revolutions, 1);
  CHECK_EQ(s.flags & iajr::kSensorIndexSeen, 0);
  // index at raw position 5100: that becomes count 0
  rig.hal.enc = {5200, 1, 5100};
  rig.advance(10000);
  CHECK(rig.last_sensor(&s));
  CHECK(s.flags & iajr::kSensorIndexSeen);
  CHECK_EQ(s.count, 100);
  CHECK_EQ(s.revolutions, 0);
  // backwards past the index
  rig.hal.enc = {5100 - 10, 1, 5100};
  rig.advance(10000);
  CHECK(rig.last_sensor(&s));
  CHECK_EQ(s.count, 4086);
  CHECK_EQ(s.revolutions, -1);
  // three revolutions later the index comes 3 counts early (3 counts lost): corrected
  rig.hal.enc = {5100 + 3 * 4096 - 3 + 50, 2, 5100 + 3 * 4096 - 3};
  rig.advance(10000);
  CHECK(rig.last_sensor(&s));
  CHECK_EQ(s.count, 50);
  CHECK_EQ(s.revolutions, 3);
  CHECK_EQ(rig.status().encoder_corrections, 1u);
  CHECK_EQ(rig.status().last_encoder_correction, -3);
}

// ------------------------------------------------------------------ line errors and buffers
TEST(garbage_on_the_line_is_counted_and_reported_link_survives) {
  Rig rig;
  rig.handshake();
  rig.send_pwm(45.0f);
  Bytes junk;
  uint32_t x = 7;
  for (int i = 0; i < 3000; ++i) {
    x = x * 1664525u + 1013904223u;
    junk.push_back(static_cast<uint8_t>(x >> 24));
  }
  rig.send_raw(junk);
  rig.send_raw(Bytes(1, 0));
  rig.send_pwm(55.0f);
  for (int i = 0; i < 20; ++i) rig.advance(1000);
  CHECK_EQ(rig.hal.motor_duty_cp(), 5500);
  const iajr::Firmware::Status st = rig.status();
  CHECK(st.rx_crc_errors + st.rx_too_long > 0);
  CHECK(!rig.faults(iajr::kFaultCrcErrors).empty() || !rig.faults(iajr::kFaultRxOverflow).empty());
  CHECK_EQ(rig.fw.state(), Firmware::kLinked);
}

TEST(full_tx_buffer_drops_whole_frames_never_partial_ones) {
  Rig rig;
  rig.handshake();
  rig.hal.set_tx_capacity(30);  // less than a 41-byte SENSOR frame
  rig.advance(100000);
  rig.hal.set_tx_capacity(4096);
  rig.advance(100000);
  for (size_t i = 0; i < rig.verdicts.size(); ++i) CHECK_EQ(rig.verdicts[i], iajr::kVerdictOk);
  CHECK(rig.status().tx_dropped >= 9);
  CHECK(!rig.faults(iajr::kFaultTxOverflow).empty());
}

TEST(hardware_watchdog_is_kicked_every_step) {
  Rig rig;
  const uint32_t k0 = rig.hal.watchdog_kicks;
  rig.advance(50000, 1000);
  CHECK_EQ(rig.hal.watchdog_kicks - k0, 50u);
}
