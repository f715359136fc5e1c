"""Physics services the chapters share: static balance (Ch. III) and the centroidal momentum optimizer (Ch. VI, VII)."""
