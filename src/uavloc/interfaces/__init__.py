"""Interfaces to the outside: the command line and its JSON formats."""
