#!/usr/bin/env bash
# The Debian package as a user gets it: built from the build tree by scripts/package, unpacked
# with dpkg-deb -x (nothing is installed on this machine), then
#   - the control data: conffile, dependencies found by dpkg-shlibdeps and the Java ones;
#   - the unpacked programs run (`--version`), the launcher finds the packaged type jar;
#   - the unpacked unit passes `systemd-analyze verify` against the unpacked binary;
#   - every file the unit and the docs point at is in the package;
#   - lintian reports no error (its warnings are printed).
# Usage: check_package.sh BUILD_DIR. Exit 0 pass, 1 fail, 77 skipped (a tool is missing).
set -uo pipefail
build=$(cd "${1:?usage: check_package.sh BUILD_DIR}" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)

for tool in dpkg-deb dpkg-shlibdeps cpack lintian systemd-analyze; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "SKIPPED: $tool not found (scripts/setup-deps installs dpkg-dev, lintian and systemd)"
    exit 77
  fi
done

work=$(mktemp -d /tmp/cdpr-package-XXXXXX)
trap 'rm -rf "$work"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

deb=$("$src/scripts/package" "$build" "$work/out") || { echo "FAIL: scripts/package"; exit 1; }
echo "package: $deb"
root=$work/root
dpkg-deb -x "$deb" "$root" || { echo "FAIL: dpkg-deb -x"; exit 1; }

# Control data.
control=$(dpkg-deb -f "$deb")
conffiles=$(dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles 2>/dev/null)
[[ $conffiles == *"/etc/cdpr-servo/config.yaml"* ]] || fail "conffiles does not list /etc/cdpr-servo/config.yaml: '$conffiles'"
depends=$(dpkg-deb -f "$deb" Depends)
for dep in libc6 libstdc++6 libopencv-core libyaml-cpp liblcm1 libturbojpeg0 libsystemd0 liblcm-java libjchart2d-java; do
  [[ $depends == *"$dep"* ]] || fail "Depends lacks $dep: $depends"
done
echo "$control" | grep -E '^(Package|Version|Architecture|Depends):'

# Files the programs, the unit and the docs need.
for f in usr/bin/cdpr usr/bin/cdpr-servod usr/bin/cdpr-lcm-spy usr/share/java/cdpr_lcm_types.jar \
         usr/share/cdpr-servo/config/default.yaml usr/share/cdpr-servo/config/sim.yaml \
         etc/cdpr-servo/config.yaml lib/systemd/system/cdpr-servod.service \
         usr/share/doc/cdpr-servo/README.md usr/share/doc/cdpr-servo/docs/configuration.md \
         usr/share/doc/cdpr-servo/copyright usr/share/doc/cdpr-servo/changelog.gz; do
  [[ -e $root/$f ]] || fail "missing /$f"
done
cmp -s "$root/etc/cdpr-servo/config.yaml" "$src/config/default.yaml" || fail "/etc/cdpr-servo/config.yaml is not config/default.yaml"

# The unpacked programs run.
version=$(sed -n 's/^project(cdpr_servo VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")
for prog in cdpr cdpr-servod; do
  got=$("$root/usr/bin/$prog" --version 2>&1) || fail "$prog --version exited $?"
  [[ $got == "$prog $version" ]] || fail "$prog --version printed '$got', expected '$prog $version'"
  echo "$prog --version: $got"
done
cp_out=$(env -u CDPR_LCM_JAR "$root/usr/bin/cdpr-lcm-spy" --print-classpath 2>&1)
[[ $cp_out == *"$root/usr/share/java/cdpr_lcm_types.jar" ]] || fail "cdpr-lcm-spy does not find the packaged jar: $cp_out"

# The unit: its paths are the package's, and it verifies against the unpacked binary. verify
# checks that ExecStart is executable on this machine, so the copy it checks points ExecStart at
# the unpacked binary (same arguments); everything else is the packaged file.
unit=$root/lib/systemd/system/cdpr-servod.service
grep -q '^ExecStart=/usr/bin/cdpr-servod --config /etc/cdpr-servo/config.yaml' "$unit" || fail "ExecStart is not /usr/bin/cdpr-servod"
doc=$(sed -n 's|^Documentation=file://||p' "$unit")
[[ -n $doc && -f $root$doc ]] || fail "Documentation=file://$doc is not in the package"
mkdir -p "$work/unit"
sed "s|^ExecStart=/usr/bin/cdpr-servod|ExecStart=$root/usr/bin/cdpr-servod|" "$unit" >"$work/unit/cdpr-servod.service"
verify=$(systemd-analyze verify "$work/unit/cdpr-servod.service" 2>&1)
[[ -z $verify ]] || fail "systemd-analyze verify: $verify"

# lintian: errors fail, warnings are listed.
# (As root lintian says so on stderr; only its tags count.)
lint=$(lintian --tag-display-limit 0 "$deb" 2>/dev/null)
lint_status=$?
echo "lintian (exit $lint_status):"
echo "${lint:-  (nothing)}"
# Exit 1: errors found (its default --fail-on error); 2: lintian itself failed.
if ((lint_status != 0)) || echo "$lint" | grep -q '^E: '; then fail "lintian reports errors"; fi

if ((failures > 0)); then
  echo "$failures check(s) failed"
  exit 1
fi
echo "package checks passed"
