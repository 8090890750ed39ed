"""Cable models (exact elastic catenary and approximations); see docs/cable-models.md."""
