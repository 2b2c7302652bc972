// Arduino Due HAL of the iajr firmware. Thin: reads and writes pins and peripherals; every
// decision (watchdog, validation, faults, protocol) is in the portable core.
#include "due_hal.h"

#include "pin_map.h"

#if IAJR_SERIAL_NATIVE_USB
#define IAJR_PORT SerialUSB
#else
#define IAJR_PORT Serial
#endif

namespace {

const uint32_t kPwmPeriodCounts = VARIANT_MCK / IAJR_MOTOR_PWM_HZ;  // 84 MHz / 20 kHz = 4200
uint32_t g_pwm_channel = 0;

// ---- encoder index: latch the hardware count at the index edge
volatile uint32_t g_index_count = 0;
volatile int32_t g_index_position = 0;

inline int32_t qdec_position() { return static_cast<int32_t>(TC0->TC_CHANNEL[0].TC_CV); }

void on_index() {
  g_index_position = qdec_position();
  g_index_count = g_index_count + 1;
}

// ---- RC capture: width between the rising and the falling edge of each channel
const uint8_t kRcPins[iajr::kRcChannels] = {IAJR_PIN_RC_CH1, IAJR_PIN_RC_CH2, IAJR_PIN_RC_CH3,
                                            IAJR_PIN_RC_CH4, IAJR_PIN_RC_CH5, IAJR_PIN_RC_CH6};
volatile uint32_t g_rc_rise[iajr::kRcChannels];
volatile uint32_t g_rc_width[iajr::kRcChannels];
volatile uint32_t g_rc_last[iajr::kRcChannels];
volatile bool g_rc_seen[iajr::kRcChannels];

template <int CH>
void on_rc_edge() {
  const uint32_t t = ::micros();
  if (digitalRead(kRcPins[CH]) == HIGH) {
    g_rc_rise[CH] = t;
  } else {
    g_rc_width[CH] = t - g_rc_rise[CH];
    g_rc_last[CH] = t;
    g_rc_seen[CH] = true;
  }
}

void (*const kRcIsr[iajr::kRcChannels])() = {on_rc_edge<0>, on_rc_edge<1>, on_rc_edge<2>,
                                             on_rc_edge<3>, on_rc_edge<4>, on_rc_edge<5>};

void setup_quadrature_decoder() {
  // TC0 in quadrature-decoder position mode: TIOA0 = PHA, TIOB0 = PHB, 4x counting (EDGPHA),
  // CV0 counts up/down as a 32-bit signed position; the index does not reset it.
  pmc_enable_periph_clk(ID_TC0);
  const PinDescription& a = g_APinDescription[IAJR_PIN_ENC_A];
  const PinDescription& b = g_APinDescription[IAJR_PIN_ENC_B];
  PIO_Configure(a.pPort, PIO_PERIPH_B, a.ulPin, PIO_DEFAULT);
  PIO_Configure(b.pPort, PIO_PERIPH_B, b.ulPin, PIO_DEFAULT);
  TC0->TC_CHANNEL[0].TC_CMR = TC_CMR_TCCLKS_XC0;
  TC0->TC_BMR = TC_BMR_QDEN | TC_BMR_POSEN | TC_BMR_EDGPHA | TC_BMR_FILTER |
                TC_BMR_MAXFILT(IAJR_QDEC_MAXFILT);
  TC0->TC_CHANNEL[0].TC_CCR = TC_CCR_CLKEN | TC_CCR_SWTRG;
  pinMode(IAJR_PIN_ENC_INDEX, INPUT);
  attachInterrupt(IAJR_PIN_ENC_INDEX, on_index, RISING);
}

void setup_motor_pwm() {
  // Same channel set-up as the Arduino core's analogWrite(), at 20 kHz instead of 1 kHz.
  const PinDescription& p = g_APinDescription[IAJR_PIN_MOTOR_PWM];
  g_pwm_channel = p.ulPWMChannel;
  pmc_enable_periph_clk(PWM_INTERFACE_ID);
  PIO_Configure(p.pPort, p.ulPinType, p.ulPin, p.ulPinConfiguration);
  PWMC_ConfigureChannel(PWM_INTERFACE, g_pwm_channel, PWM_CMR_CPRE_MCK, 0, 0);
  PWMC_SetPeriod(PWM_INTERFACE, g_pwm_channel, static_cast<uint16_t>(kPwmPeriodCounts));
  PWMC_SetDutyCycle(PWM_INTERFACE, g_pwm_channel, 0);
  PWMC_EnableChannel(PWM_INTERFACE, g_pwm_channel);
}

}  // namespace

void DueHal::begin() {
  // motor first: direction defined, duty 0, then wake the driver
  pinMode(IAJR_PIN_MOTOR_DIR, OUTPUT);
  digitalWrite(IAJR_PIN_MOTOR_DIR, IAJR_DIR_LEVEL_POSITIVE);
  setup_motor_pwm();
  pinMode(IAJR_PIN_MOTOR_FLT, INPUT_PULLUP);
  pinMode(IAJR_PIN_MOTOR_SLP, OUTPUT);
  digitalWrite(IAJR_PIN_MOTOR_SLP, HIGH);

  setup_quadrature_decoder();
  analogReadResolution(12);
  pinMode(IAJR_PIN_CONTACT, INPUT_PULLUP);
  for (uint8_t ch = 0; ch < iajr::kRcChannels; ++ch) {
    g_rc_seen[ch] = false;
    pinMode(kRcPins[ch], INPUT);
    attachInterrupt(kRcPins[ch], kRcIsr[ch], CHANGE);
  }
#if IAJR_SERIAL_NATIVE_USB
  IAJR_PORT.begin(0);
#else
  IAJR_PORT.begin(IAJR_SERIAL_BAUD);
#endif
}

uint32_t DueHal::micros() { return ::micros(); }

iajr::EncoderRaw DueHal::read_encoder() {
  iajr::EncoderRaw e;
  noInterrupts();
  e.position = qdec_position();
  e.index_count = g_index_count;
  e.index_position = g_index_position;
  interrupts();
  return e;
}

uint16_t DueHal::read_ir_adc() { return static_cast<uint16_t>(analogRead(IAJR_PIN_IR)); }

uint16_t DueHal::read_battery_mv() {
  const uint64_t adc = analogRead(IAJR_PIN_BATTERY);
  const uint64_t mv = adc * IAJR_ADC_REF_MV * (IAJR_BATTERY_R_TOP_OHM + IAJR_BATTERY_R_BOTTOM_OHM) /
                      (4095ULL * IAJR_BATTERY_R_BOTTOM_OHM);
  return static_cast<uint16_t>(mv > 0xFFFF ? 0xFFFF : mv);
}

bool DueHal::read_contact() {
  const bool high = digitalRead(IAJR_PIN_CONTACT) == HIGH;
  return IAJR_CONTACT_ACTIVE_LOW ? !high : high;
}

void DueHal::read_rc(iajr::RcRaw* out) {
  const uint32_t now = ::micros();
  for (uint8_t ch = 0; ch < iajr::kRcChannels; ++ch) {
    noInterrupts();
    const bool seen = g_rc_seen[ch];
    const uint32_t width = g_rc_width[ch];
    const uint32_t last = g_rc_last[ch];
    interrupts();
    out->width_us[ch] = static_cast<uint16_t>(width > 0xFFFF ? 0xFFFF : width);
    out->age_us[ch] = seen ? now - last : 0xFFFFFFFFu;
  }
}

bool DueHal::read_driver_fault() { return digitalRead(IAJR_PIN_MOTOR_FLT) == LOW; }

void DueHal::write_motor(uint16_t magnitude_cp, bool reverse) {
  const uint32_t mag = magnitude_cp > 10000 ? 10000 : magnitude_cp;
  const uint32_t counts = mag * kPwmPeriodCounts / 10000u;
  const int positive = IAJR_DIR_LEVEL_POSITIVE;
  digitalWrite(IAJR_PIN_MOTOR_DIR, reverse ? (positive == LOW ? HIGH : LOW) : positive);
  PWMC_SetDutyCycle(PWM_INTERFACE, g_pwm_channel, static_cast<uint16_t>(counts));
}

size_t DueHal::serial_read(uint8_t* buf, size_t cap) {
  size_t n = 0;
  while (n < cap && IAJR_PORT.available() > 0) buf[n++] = static_cast<uint8_t>(IAJR_PORT.read());
  return n;
}

size_t DueHal::serial_tx_free() {
#if IAJR_SERIAL_NATIVE_USB
  return 64;  // USB CDC: one bulk packet; write() waits for the endpoint while the host reads
#else
  const int n = IAJR_PORT.availableForWrite();  // UART ring buffer (128 bytes on the Due)
  return n > 0 ? static_cast<size_t>(n) : 0;
#endif
}

size_t DueHal::serial_write(const uint8_t* data, size_t len) { return IAJR_PORT.write(data, len); }

void DueHal::kick_watchdog() { watchdogReset(); }

uint8_t DueHal::reset_cause() {
  return static_cast<uint8_t>((RSTC->RSTC_SR & RSTC_SR_RSTTYP_Msk) >> RSTC_SR_RSTTYP_Pos);
}

iajr::Config due_config() {
  iajr::Config c = iajr::default_config();
  c.counts_per_rev = 4 * IAJR_ENCODER_LINES;
  c.low_battery_mv = IAJR_LOW_BATTERY_MV;
  return c;
}
