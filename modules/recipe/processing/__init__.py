"""A Recipe image processing server (`python -m modules.recipe.processing --set name=ip1`)."""
