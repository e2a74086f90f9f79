"""Analysis: rows and arrays in, numbers and tables of numbers out; no drawing and no files.

Statistics (:mod:`.statistics`), normalised scores and their aggregates
(:mod:`.scores`), anytime measures (:mod:`.anytime`), per-tuner summaries
(:mod:`.summary`), the study's tables (:mod:`.study`) and landscape cards
(:mod:`.landscape`).
"""
