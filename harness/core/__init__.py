"""The parts every engine builds on: errors, the FMI layer, systems, wiring, masters, the
loop in C, result files and the definition of tracking error."""
