"""The sensor stream: blocks, analysis windows cut from them, hysteresis of decisions."""
