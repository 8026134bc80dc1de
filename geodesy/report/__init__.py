"""Human-readable reports of estimation results."""

from geodesy.report.text import format_deformation_report, format_similarity_report

__all__ = ["format_deformation_report", "format_similarity_report"]
