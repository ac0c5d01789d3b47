"""Genotypes: the body's gene regulatory network and the brain's CPPN."""
