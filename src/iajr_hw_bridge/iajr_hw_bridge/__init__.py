"""Serial protocol to the Arduino Due firmware, the hardware bridge node and an emulated Due on a pseudo-terminal."""
