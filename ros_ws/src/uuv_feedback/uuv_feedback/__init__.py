"""The saturated PD feedback law and the high-rate feedback node."""
