"""The simulated airborne side: plant, sensors, MCU firmware, radio."""
