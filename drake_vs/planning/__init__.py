"""Planning from demonstrations (seed 001 chapter 6.4): see docs/planning.md."""
