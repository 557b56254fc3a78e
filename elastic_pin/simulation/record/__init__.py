"""What a run leaves: the result object, its construction, concatenation and continuation, the
rules a record follows, and saving and loading (bounded, validated) with the robot's record.
"""
