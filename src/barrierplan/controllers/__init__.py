"""controllers stage (see docs/design.md)."""
