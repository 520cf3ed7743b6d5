"""informative"""
