# Installation (`cmake --install`) and the Debian package (`scripts/package`, CPack DEB).
# Included at the end of the top CMakeLists.txt, after every target exists.
#
# Layout under the prefix (/usr/local by hand, /usr in the package):
#   bin/cdpr, bin/cdpr-servod, bin/cdpr-lcm-spy        the programs and the lcm-spy launcher
#   share/java/cdpr_lcm_types.jar                      the message types for lcm-spy (lcm/)
#   share/cdpr-servo/config/{default,sim}.yaml         pristine configs
#   share/doc/cdpr-servo/README.md, docs/              the documentation the unit points at
#   lib/systemd/system/cdpr-servod.service             (the package: /lib/systemd/system)
#   /etc/cdpr-servo/config.yaml                        the unit's config (never overwritten)

install(TARGETS cdpr RUNTIME DESTINATION bin)
# Named so it does not shadow Debian's /usr/bin/lcm-spy (which fails on Java 17).
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/lcm-spy DESTINATION bin RENAME cdpr-lcm-spy)
install(FILES config/default.yaml config/sim.yaml DESTINATION share/cdpr-servo/config)
install(FILES README.md DESTINATION share/doc/cdpr-servo)
install(DIRECTORY docs/ DESTINATION share/doc/cdpr-servo/docs)

# The unit in config/ names the /usr/local paths of a hand install; the installed copy names the
# prefix it is installed under (decided at install time: the package installs with /usr), so
# ExecStart and Documentation= point at files that exist.
install(CODE "
  set(prefix \"\${CMAKE_INSTALL_PREFIX}\")
  file(READ \"${PROJECT_SOURCE_DIR}/config/cdpr-servod.service\" unit)
  string(REPLACE \"/usr/local/\" \"\${prefix}/\" unit \"\${unit}\")
  set(unit_dir \"\${prefix}/lib/systemd/system\")
  if(prefix STREQUAL \"/usr\")
    set(unit_dir /lib/systemd/system)  # Debian 12's place for packaged units
  endif()
  file(WRITE \"${PROJECT_BINARY_DIR}/install-staging/cdpr-servod.service\" \"\${unit}\")
  # file(INSTALL) puts DESTDIR in front by itself.
  file(INSTALL \"${PROJECT_BINARY_DIR}/install-staging/cdpr-servod.service\" DESTINATION \"\${unit_dir}\"
       PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ)")

# --- Debian package -----------------------------------------------------------------------
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME cdpr-servo)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "cdpr-servo")
set(CPACK_PACKAGE_CONTACT "cdpr-servo maintainers <maintainers@users.noreply.cdprservo.example>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "vision servoing for planar cable-driven parallel robots")
# Lines of at most 80 characters (Debian policy for the extended description).
set(CPACK_PACKAGE_DESCRIPTION
    "A webcam watches red square landmarks on the pulleys and on the end-effector\n\
of a planar cable robot. The daemon cdpr-servod measures the effector in\n\
millimetres, calibrates the robot's geometry from what it sees and drives four\n\
steppers through a grbl-protocol board. The cdpr command line detects,\n\
calibrates, brings up a board and commands the daemon over LCM.")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_PREFIX /usr)  # the prefix of the install CPack runs (with DESTDIR staging)
# DESTDIR staging: the absolute /etc and /lib paths above land in the package, not on this machine.
set(CPACK_SET_DESTDIR ON)
set(CPACK_STRIP_FILES ON)
# The shared libraries the binaries link, as dpkg-shlibdeps finds them; the jar and the
# launcher need Java, LCM's jar and jchart2d at run time.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "default-jre-headless | java-runtime-headless, liblcm-java, libjchart2d-java")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "liblcm-bin")
# The default config is the user's to edit: a conffile, so an upgrade keeps the robot's settings.
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${PROJECT_SOURCE_DIR}/packaging/conffiles)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# Debian's copyright file and changelog (native package), installed into the doc directory.
install(FILES packaging/copyright DESTINATION share/doc/cdpr-servo)
install(CODE "
  file(MAKE_DIRECTORY \"${PROJECT_BINARY_DIR}/install-staging\")
  execute_process(COMMAND gzip -9n -c \"${PROJECT_SOURCE_DIR}/packaging/changelog\"
                  OUTPUT_FILE \"${PROJECT_BINARY_DIR}/install-staging/changelog.gz\")
  file(INSTALL \"${PROJECT_BINARY_DIR}/install-staging/changelog.gz\"
       DESTINATION \"\${CMAKE_INSTALL_PREFIX}/share/doc/cdpr-servo\")")
include(CPack)
