"""Reporting: draws and writes what analysis computed (markdown, CSV, figures); computes no statistic."""
