"""One run end to end: the runner, its log and summary, the typed results, the a-priori check
report, comparisons, the output folders that never cost a user a file, budgets and plots.
"""
