// Pin map and wiring of the iajr Arduino Due (the thesis's hardware, section 5.2). The bring-up
// guide refers to this file; change a pin here and nowhere else.
//
// The Due's I/O is 3.3 V and NOT 5 V tolerant: 5 V signals (encoder, RC receiver outputs if
// they swing to 5 V) need level shifting (e.g. a 74LVC245 powered at 3.3 V, or open-collector
// outputs pulled up to 3.3 V).
//
//  what                          Due pin        SAM3X   notes
//  ----------------------------  -------------  ------  ---------------------------------------
//  serial to the host            USB "programming" port (UART0 through the ATmega16U2) at
//                                250000 baud 8N1, or the native USB port (IAJR_SERIAL_NATIVE_USB)
//  encoder A   (CALT GHS38)      D2             PB25    TIOA0: TC0 quadrature decoder PHA
//  encoder B                     D13            PB27    TIOB0: TC0 quadrature decoder PHB (the
//                                                       "L" LED hangs off D13 through a buffer)
//  encoder index Z               A6 (D60)       PA3     pin interrupt latches TC0's count
//  Sharp IR GP2Y0A41SK0F out     A0             PA16    12-bit ADC, 0..3.3 V
//  battery (divider)             A1             PA24    47 k / 10 k: 12.6 V -> 2.21 V
//  spring contact switch         D22            PB26    to GND, internal pull-up (closed = LOW)
//  RC receiver FS-R6B CH1..CH6   D24..D29               servo pulses, pin-change interrupts
//  Pololu G2 18v17 PWM           D7             PC23    PWML6, hardware PWM at 20 kHz
//  Pololu G2 18v17 DIR           D8             PC22    LOW: current OUTA -> OUTB
//  Pololu G2 18v17 SLP           D9             PC21    driven HIGH (awake) after set-up
//  Pololu G2 18v17 FLT           D11            PD7     open drain, LOW = fault; internal pull-up
//  (SPI header: free for the thesis's microSD logger; D4, D10, D52 left free for its CS)
//
// While the Due is in reset or booting its pins float: the G2 pulls PWM low (brake, no drive),
// so the motor is never driven before the firmware runs.
#ifndef IAJR_PIN_MAP_H
#define IAJR_PIN_MAP_H

// ------------------------------------------------------------------ serial link
// 0: programming port `Serial` (opening it resets the board through the 16U2; the host waits for
//    the HELLO). 1: native USB `SerialUSB` (no reset on open; baud ignored). Never open either
//    port at 1200 baud: that erases the flash.
#ifndef IAJR_SERIAL_NATIVE_USB
#define IAJR_SERIAL_NATIVE_USB 0
#endif
#define IAJR_SERIAL_BAUD 250000UL  // 84 MHz / (16 x 21) = 250000 exactly; the 16U2 too

// ------------------------------------------------------------------ encoder
#define IAJR_PIN_ENC_A 2
#define IAJR_PIN_ENC_B 13
#define IAJR_PIN_ENC_INDEX A6
#define IAJR_ENCODER_LINES 1024    // pulses per revolution; 4x decoding gives 4096 counts
#define IAJR_QDEC_MAXFILT 10       // glitch filter: pulses < (10+1) x 12 ns = 131 ns ignored

// ------------------------------------------------------------------ analog sensors
#define IAJR_PIN_IR A0
#define IAJR_PIN_BATTERY A1
#define IAJR_BATTERY_R_TOP_OHM 47000UL     // battery + to A1
#define IAJR_BATTERY_R_BOTTOM_OHM 10000UL  // A1 to GND
#define IAJR_ADC_REF_MV 3300UL
#define IAJR_LOW_BATTERY_MV 9000   // 3S LiPo, 3.0 V per cell; 0 disables (bench supply, no divider)

// ------------------------------------------------------------------ contact switch
#define IAJR_PIN_CONTACT 22
#define IAJR_CONTACT_ACTIVE_LOW 1

// ------------------------------------------------------------------ RC receiver (FlySky FS-R6B)
#define IAJR_PIN_RC_CH1 24
#define IAJR_PIN_RC_CH2 25
#define IAJR_PIN_RC_CH3 26
#define IAJR_PIN_RC_CH4 27
#define IAJR_PIN_RC_CH5 28
#define IAJR_PIN_RC_CH6 29

// ------------------------------------------------------------------ motor driver (Pololu G2 18v17)
#define IAJR_PIN_MOTOR_PWM 7
#define IAJR_PIN_MOTOR_DIR 8
#define IAJR_PIN_MOTOR_SLP 9
#define IAJR_PIN_MOTOR_FLT 11
#define IAJR_MOTOR_PWM_HZ 20000UL  // inaudible; the G2 accepts up to 100 kHz
// DIR level for positive duty (positive duty turns the spinner towards positive theta,
// counter-clockwise seen from the motor side). If it turns the other way, flip this.
#define IAJR_DIR_LEVEL_POSITIVE LOW

// ------------------------------------------------------------------ hardware watchdog
// Resets the Due if loop() stalls this long (the core calls step() every few microseconds).
#define IAJR_HW_WATCHDOG_MS 250

#endif
