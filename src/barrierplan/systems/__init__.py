"""systems stage (see docs/design.md)."""
