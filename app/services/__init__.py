"""Service functions: the only place that converts between arrays and schemas."""
