"""The file formats of SPEC.md: environment files (§1) and plan documents (§2)."""
