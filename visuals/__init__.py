"""What users look at: the result figures in the style of the paper (:mod:`.plots`).

Every figure is drawn headless (matplotlib's Agg canvas); matplotlib is imported only here.
"""
