"""barriers stage (see docs/design.md)."""
