"""Recipe's capture server (`python -m modules.recipe.capture`, module `recipe`)."""
