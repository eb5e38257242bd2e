"""Running many training/eval jobs and writing their outputs atomically."""
