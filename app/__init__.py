"""The REST service of the geodesy library (FastAPI)."""
