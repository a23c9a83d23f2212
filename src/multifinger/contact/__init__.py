"""Contact models between fingertips and a grasped object."""

from multifinger.contact.contact_model import ContactModel
from multifinger.contact.linear_spring import DEFAULT_OBJECT_STIFFNESS, LinearSpring
from multifinger.contact.spring_damper import SpringDamper

__all__ = ["DEFAULT_OBJECT_STIFFNESS", "ContactModel", "LinearSpring", "SpringDamper"]
