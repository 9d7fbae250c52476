"""hunting_control."""
