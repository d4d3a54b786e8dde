"""Pictures of a drive: the pybullet front camera and the chase view a person watches."""
