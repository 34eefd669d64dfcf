"""The robot described as frozen, validated objects; TOML in and out, with units."""

from .io import design_from_mapping, design_to_toml, load_design, loads_design, save_design, update_design_file
from .schema import SECTIONS, Body, Contact, Derived, Design, Drive, Flap, Fluid, Magnets, Rotor, Solver, Thrust, parse_field, spec_of

__all__ = [
    "SECTIONS", "Body", "Contact", "Derived", "Design", "Drive", "Flap", "Fluid", "Magnets", "Rotor", "Solver",
    "Thrust", "design_from_mapping", "design_to_toml", "load_design", "loads_design", "save_design", "update_design_file",
    "parse_field", "spec_of",
]
