"""The planargrasp command line.

Thin glue over the library: arguments, atomic outputs, clear errors (main).
"""
