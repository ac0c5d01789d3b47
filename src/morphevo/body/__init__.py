"""Modules, the body tree and its grid layout, body files, the MJCF builder, pictures of bodies."""
