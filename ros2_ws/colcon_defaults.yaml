# colcon defaults for this workspace; scripts/lib/common.sh points
# COLCON_DEFAULTS_FILE here. The packages live at the repository root; vendor/tf2_msgs is
# upstream's tf2_msgs interface package (no PyPI wheel; over a system install it overlays the
# same definitions).
build:
  base-paths: ["vendor/tf2_msgs", "../netuav_msgs", "../netuav_common", "../netuav_ground", "../netuav_vehicle", "../netuav_netem", "../netuav_bag", "../netuav_sim", "../netuav_paper", "../netuav_testing", "../tests"]
  build-base: build
  install-base: install
  cmake-args: ["-DBUILD_TESTING=ON", "-DCMAKE_BUILD_TYPE=Release"]
# ../tests is the package netuav_system_tests (the cross-package tests); it test-depends on every
# other package, so a plain `colcon test` starts it when their unit tests are done (scripts/test.sh
# runs it beside them, in a second colcon).
test:
  base-paths: ["../netuav_msgs", "../netuav_common", "../netuav_ground", "../netuav_vehicle", "../netuav_netem", "../netuav_bag", "../netuav_sim", "../netuav_paper", "../netuav_testing", "../tests"]
  build-base: build
  install-base: install
  return-code-on-test-failure: true
test-result:
  test-result-base: build
