this is not XML at all {
  joint: arm_j1
}
