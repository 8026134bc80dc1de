"""Readers for station files."""

from geodesy.io.csv import CSV_COLUMNS, read_station_csv

__all__ = ["CSV_COLUMNS", "read_station_csv"]
