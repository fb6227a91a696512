# A limits file naming a joint the Panda does not have.
joints:
  panda_joint9: {acceleration: 1.0}
