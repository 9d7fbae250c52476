"""hunting_sim."""
