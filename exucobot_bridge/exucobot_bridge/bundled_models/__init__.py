"""Bundled user models; each is a plain module with ``build(mbs, params) -> ModelBuild``.

* ``pendulum``: the thesis's spherical pendulum (0.5 m massless rod, 6 kg tip).
* ``mass_spring_damper``: a 3-D point mass on springs and dampers.

Load one with ``InteractiveModel.load("pendulum")``.
"""
