"""exuCobot VR sync: mirrored Exudyn scene driven by MbsState (issue #7)."""
