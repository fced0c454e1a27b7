"""simulation stage (see docs/design.md)."""
