rig:
  links: [}
