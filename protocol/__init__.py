"""Pure, sans-IO codecs and link state machines shared by the vehicle and the ground station."""
