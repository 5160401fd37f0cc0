# Installing vemx (`cmake --install build [--prefix DIR]`) and its Debian package (`cpack -G DEB` in a build
# configured with -DCMAKE_INSTALL_PREFIX=/usr; docker/Dockerfile makes it so). What is installed:
#   PREFIX/bin            vemx, vemx-server, vemx-explore, vemx-sim, vemx-memory, vemx-train
#   PREFIX/share/vemx     the default models (models/) and the experiment's figure script, found at run time
#                         beside PREFIX/bin (vemx/common/shipped_data.hpp), so nothing of the build tree is needed
#   PREFIX/share/doc/vemx README.md, PROTOCOL.md, the report's schema, the copyright and changelog
#   SYSCONFDIR/vemx       server.yaml: every field with its default, data in /var/lib/vemx
#   the systemd unit      vemx-server.service (/lib/systemd/system with the prefix /usr, as Debian 12 has it)
# The package adds the maintainer scripts of packaging/debian: the system user vemx, /var/lib/vemx and the
# clients' token /etc/vemx/token on install; on purge the user, token and configuration go, the data stays.
include(GNUInstallDirs)
# `cmake --install` and cpack install what is built and build nothing more (else cpack would first build every
# test): build the executables first.
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY TRUE)

set(VEMX_PACKAGING_DIR ${PROJECT_SOURCE_DIR}/packaging)
set(VEMX_PACKAGING_BUILD_DIR ${PROJECT_BINARY_DIR}/packaging)
set(VEMX_SHARE_DIR ${CMAKE_INSTALL_DATADIR}/vemx)
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(VEMX_UNIT_DIR /lib/systemd/system)
else()
  set(VEMX_UNIT_DIR ${CMAKE_INSTALL_PREFIX}/lib/systemd/system)
endif()

install(TARGETS vemx vemx-server vemx-explore vemx-sim vemx-memory vemx-train RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/model_store/defaults/ DESTINATION ${VEMX_SHARE_DIR}/models)
install(FILES ${PROJECT_SOURCE_DIR}/scripts/plot_experiment.py DESTINATION ${VEMX_SHARE_DIR})

# The configuration as vemx-server prints it with the package's two changes, and the unit, made at build time.
set(VEMX_MODELS_DIR ${CMAKE_INSTALL_FULL_DATADIR}/vemx/models)
set(VEMX_BIN_DIR ${CMAKE_INSTALL_FULL_BINDIR})
set(VEMX_DOC_DIR ${CMAKE_INSTALL_FULL_DOCDIR})
set(VEMX_CONFIG_DIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/vemx)
configure_file(${VEMX_PACKAGING_DIR}/server-overrides.yaml ${VEMX_PACKAGING_BUILD_DIR}/server-overrides.yaml @ONLY)
configure_file(${VEMX_PACKAGING_DIR}/vemx-server.service.in ${VEMX_PACKAGING_BUILD_DIR}/vemx-server.service @ONLY)
add_custom_command(
  OUTPUT ${VEMX_PACKAGING_BUILD_DIR}/server.yaml
  COMMAND sh -c "'$<TARGET_FILE:vemx-server>' --config '${VEMX_PACKAGING_BUILD_DIR}/server-overrides.yaml' --print-config > '${VEMX_PACKAGING_BUILD_DIR}/server.yaml'"
  DEPENDS vemx-server ${VEMX_PACKAGING_BUILD_DIR}/server-overrides.yaml
  COMMENT "the package's /etc/vemx/server.yaml"
  VERBATIM)
add_custom_command(
  OUTPUT ${VEMX_PACKAGING_BUILD_DIR}/changelog.gz
  COMMAND gzip -9 -n -c ${VEMX_PACKAGING_DIR}/debian/changelog > ${VEMX_PACKAGING_BUILD_DIR}/changelog.gz
  DEPENDS ${VEMX_PACKAGING_DIR}/debian/changelog
  VERBATIM)
add_custom_target(vemx_packaging_files ALL DEPENDS ${VEMX_PACKAGING_BUILD_DIR}/server.yaml ${VEMX_PACKAGING_BUILD_DIR}/changelog.gz)
file(WRITE ${VEMX_PACKAGING_BUILD_DIR}/conffiles "${VEMX_CONFIG_DIR}/server.yaml\n")

install(FILES ${VEMX_PACKAGING_BUILD_DIR}/server.yaml DESTINATION ${VEMX_CONFIG_DIR})
install(FILES ${VEMX_PACKAGING_BUILD_DIR}/vemx-server.service DESTINATION ${VEMX_UNIT_DIR})
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/proto/PROTOCOL.md ${PROJECT_SOURCE_DIR}/explorer/report.schema.json
              ${VEMX_PACKAGING_DIR}/debian/copyright ${VEMX_PACKAGING_BUILD_DIR}/changelog.gz
        DESTINATION ${CMAKE_INSTALL_DOCDIR})

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME vemx)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "vemx developers <vemx@example.org>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "exploration service for mobile robots driven by visual episodic memory")
# The extended description (the summary above is its first line); CPack indents each line and writes an empty
# one as " .".
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "vemx-server hosts a simulated or a ROS 2 robot, a convolutional-LSTM episodic
memory and a frontier planner whose frontiers become cheaper where the
memory's reconstruction of the camera frames is poor, so the robot finds
rooms with static and dynamic anomalies first. Clients start trials, stream
SSIM and maps, swap models and fetch reports over a binary TCP protocol.

This package holds the server (a systemd service), the vemx client, the
stand-alone trial runner, the simulator's and the memory's tools and the
default models.")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# Beyond the shared libraries: adduser for the system user; Mesa's EGL and its drivers, which libEGL loads at
# run time (docker/dlopen-packages.txt); Python and matplotlib draw the experiment's figures.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser, libegl-mesa0, libgl1-mesa-dri")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "python3, python3-matplotlib, python3-numpy")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    "${VEMX_PACKAGING_BUILD_DIR}/conffiles;${VEMX_PACKAGING_DIR}/debian/postinst;${VEMX_PACKAGING_DIR}/debian/prerm;${VEMX_PACKAGING_DIR}/debian/postrm")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_STRIP_FILES TRUE)
include(CPack)
