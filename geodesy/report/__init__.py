"""Human-readable reports of estimation results."""

from geodesy.report.text import format_similarity_report

__all__ = ["format_similarity_report"]
