"""`cdpm report`: figures and a self-contained HTML page of a plan folder, a comparison of two, and an execution.

matplotlib is imported only when a figure is drawn.
"""
from .build import build_report

__all__ = ["build_report"]
