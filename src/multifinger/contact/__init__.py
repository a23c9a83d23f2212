"""Contact models between fingertips and a grasped object."""

from multifinger.contact.contact_model import CONTACT_LAWS, ContactModel
from multifinger.contact.linear_spring import (
    DEFAULT_OBJECT_STIFFNESS,
    LinearSpring,
    LinearSpringSpec,
)
from multifinger.contact.spring_damper import SpringDamper, SpringDamperSpec

__all__ = [
    "CONTACT_LAWS",
    "DEFAULT_OBJECT_STIFFNESS",
    "ContactModel",
    "LinearSpring",
    "LinearSpringSpec",
    "SpringDamper",
    "SpringDamperSpec",
]
