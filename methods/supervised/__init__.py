"""Supervised learners of the upper level (the imitation method's regressors), imported when
a fit needs them."""
