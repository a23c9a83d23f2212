"""Contact models between fingertips and a grasped object."""

from multifinger.contact.contact_model import CONTACT_LAWS, ContactModel
from multifinger.contact.coulomb_contact import CoulombContact, NormalLaw
from multifinger.contact.coulomb_spec import CoulombContactSpec
from multifinger.contact.linear_spring import (
    DEFAULT_OBJECT_STIFFNESS,
    LinearSpring,
    LinearSpringSpec,
)
from multifinger.contact.spring_damper import SpringDamper, SpringDamperSpec
from multifinger.contact.stiffness_limit import (
    STABLE_OMEGA_DT,
    check_contact_stiffness,
    max_contact_stiffness,
)

__all__ = [
    "CONTACT_LAWS",
    "DEFAULT_OBJECT_STIFFNESS",
    "STABLE_OMEGA_DT",
    "ContactModel",
    "CoulombContact",
    "CoulombContactSpec",
    "LinearSpring",
    "LinearSpringSpec",
    "NormalLaw",
    "SpringDamper",
    "SpringDamperSpec",
    "check_contact_stiffness",
    "max_contact_stiffness",
]
