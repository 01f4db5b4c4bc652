"""Bytes and files <-> RadarFrame: TI UART codec, TI .cfg files, serial radar, recordings."""
