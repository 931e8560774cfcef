"""Classical primitive sets to compare learned skills against.

Green & Kelly's minimum-dispersion path sets (and any other hand-designed set),
each exposed through the planner's primitive interface.
"""
