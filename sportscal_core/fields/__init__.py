"""Field templates as data: painted markings of each sport in the field frame (metres, Z = 0)."""

from .template import FieldTemplate, available_sports, load_template

__all__ = ["FieldTemplate", "available_sports", "load_template"]
