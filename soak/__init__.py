"""Long-run (soak) checks, run by hand: python -m soak.run [--duration 1800]."""
