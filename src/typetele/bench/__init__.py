"""Benchmarks behind ``typetele bench ...``; each returns measured numbers."""
