//! Sensor models: truth in, measurements out.
