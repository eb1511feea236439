"""Readers and writers: ParaView series (VTK XML), CSV tables, run folders."""
