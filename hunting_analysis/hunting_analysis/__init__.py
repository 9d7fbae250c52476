"""hunting_analysis."""
