"""The Jinja2 templates of codegen, shipped as package data (see f2bp_sym.codegen.environment)."""
