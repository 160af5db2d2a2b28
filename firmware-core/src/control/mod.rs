//! Control laws as plain libraries (PX4 style): no parameters read, no modes, just math.
