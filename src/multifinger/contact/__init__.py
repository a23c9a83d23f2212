"""Contact models between fingertips and a grasped object."""

from multifinger.contact.contact_model import ContactModel
from multifinger.contact.coulomb_contact import CoulombContact, NormalLaw
from multifinger.contact.linear_spring import DEFAULT_OBJECT_STIFFNESS, LinearSpring
from multifinger.contact.spring_damper import SpringDamper
from multifinger.contact.stiffness_limit import (
    STABLE_OMEGA_DT,
    check_contact_stiffness,
    max_contact_stiffness,
)

__all__ = [
    "DEFAULT_OBJECT_STIFFNESS",
    "STABLE_OMEGA_DT",
    "ContactModel",
    "CoulombContact",
    "LinearSpring",
    "NormalLaw",
    "SpringDamper",
    "check_contact_stiffness",
    "max_contact_stiffness",
]
