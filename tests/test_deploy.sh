#!/usr/bin/env bash
# deploy/ checked as far as this machine can: the systemd unit verifies (systemd-analyze) with a
# low exposure score; the Dockerfile's stages run the scripts of deploy/ (build.sh, and
# common.sh's run-time list); the install step of the build stage (ehatune_install_to) works on
# this build and gives a binary whose shared libraries all come from the run-time packages.
#   test_deploy.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src="$1"
build="$2"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# --- scripts parse -------------------------------------------------------------------------------
for f in "$src"/deploy/*.sh; do bash -n "$f" || fail "$f does not parse"; done

# --- systemd unit ----------------------------------------------------------------------------------
command -v systemd-analyze >/dev/null || fail "systemd-analyze missing (deploy/common.sh EHATUNE_TEST_PACKAGES)"
unit="$src/deploy/ehatune.service"
grep -qx 'ExecStart=/usr/local/bin/ehatune serve --config /etc/ehatune/ehatune.conf' "$unit" \
  || fail "ExecStart is not the installed binary with the config file"
for line in DynamicUser=yes User=ehatune StateDirectory=ehatune Restart=on-failure \
            RestartPreventExitStatus=2 NoNewPrivileges=yes ProtectSystem=strict ProtectHome=yes \
            PrivateTmp=yes PrivateDevices=yes CapabilityBoundingSet= \
            'RestrictAddressFamilies=AF_INET AF_INET6 AF_UNIX' SystemCallFilter=@system-service; do
  grep -qx -- "$line" "$unit" || fail "the unit lacks $line"
done
# verify needs the ExecStart binary: a copy of the unit runs the one of this build.
mkdir "$tmp/unit"
sed "s|/usr/local/bin/ehatune|$build/cli/ehatune|" "$unit" > "$tmp/unit/ehatune.service"
out="$(systemd-analyze verify "$tmp/unit/ehatune.service" 2>&1)" || fail "systemd-analyze verify: $out"
[ -z "$out" ] || fail "systemd-analyze verify warns: $out"
score="$(systemd-analyze security --offline=yes "$tmp/unit/ehatune.service" 2>&1 \
         | sed -n 's/.*Overall exposure level for ehatune.service: \([0-9.]*\).*/\1/p')"
[ -n "$score" ] || fail "no exposure level from systemd-analyze security"
awk -v s="$score" 'BEGIN { exit !(s <= 2.0) }' || fail "exposure level $score > 2.0"
echo "systemd unit: verified, exposure level $score"

# --- Dockerfile --------------------------------------------------------------------------------
docker="$src/deploy/Dockerfile"
[ "$(grep -c '^FROM ' "$docker")" -eq 2 ] || fail "the Dockerfile is not two stages"
grep -qx 'FROM debian:12 AS build' "$docker" || fail "the build stage is not Debian 12"
grep -qx 'FROM debian:12-slim' "$docker" || fail "the runtime stage is not Debian 12 slim"
grep -qx 'RUN ./deploy/build.sh /opt/ehatune' "$docker" || fail "the build stage does not run deploy/build.sh"
grep -q 'ehatune_install_runtime' "$docker" || fail "the runtime stage does not use common.sh's list"
grep -qx 'USER ehatune' "$docker" || fail "the container does not run as the ehatune user"
grep -qx 'VOLUME \["/var/lib/ehatune"\]' "$docker" || fail "no volume for the data directory"
grep -q '^HEALTHCHECK ' "$docker" || fail "no health check"
grep -q '/healthz' "$docker" || fail "the health check does not ask /healthz"
grep -qx 'EXPOSE 8080' "$docker" || fail "port 8080 not exposed"
grep -q 'build-\*' "$src/.dockerignore" || fail ".dockerignore does not keep build trees out"
# build.sh is install-missing + build + install, the functions CI runs (test.sh) and this test.
grep -qx 'ehatune_install_missing' "$src/deploy/build.sh" || fail "build.sh does not install packages"
grep -q '^ehatune_build ' "$src/deploy/build.sh" || fail "build.sh does not build"
grep -qx 'ehatune_install_to "$prefix"' "$src/deploy/build.sh" || fail "build.sh does not install"

# --- the build stage's install step, on this build ---------------------------------------------
(EHATUNE_BUILD="$build" && source "$src/deploy/common.sh" && ehatune_install_to "$tmp/prefix") \
  > "$tmp/install.log" || { cat "$tmp/install.log"; fail "ehatune_install_to"; }
bin="$tmp/prefix/bin/ehatune"
[ -x "$bin" ] || fail "no bin/ehatune after ehatune_install_to"
"$bin" serve --print-config --db :memory: > /dev/null || fail "the installed binary does not run"
"$bin" serve --print-config --config "$src/deploy/ehatune.conf.example" --auth-tokens /dev/null \
  >/dev/null 2>&1 && fail "an empty tokens file was accepted"

# Every shared library the binary needs comes from a run-time package (or the base image).
runtime="$(source "$src/deploy/common.sh" && echo "${EHATUNE_RUNTIME_PACKAGES[*]}")"
base="libc6 libstdc++6 libgcc-s1"
while read -r lib; do
  path="$(ldd "$bin" | awk -v l="$lib" '$1 == l { print $3 }')"
  [ -n "$path" ] || fail "$lib is not found"
  owner=""
  for p in "$path" "$(readlink -f "$path")" "${path#/usr}" "/usr$path"; do
    owner="$(dpkg -S "$p" 2>/dev/null | head -1 | cut -d: -f1)" && [ -n "$owner" ] && break
  done
  [ -n "$owner" ] || fail "no package owns $path"
  case " $runtime $base " in
    *" $owner "*) echo "  $lib: $owner" ;;
    *) fail "$lib comes from $owner, which EHATUNE_RUNTIME_PACKAGES does not list" ;;
  esac
done < <(readelf -d "$bin" | sed -n 's/.*(NEEDED).*\[\(.*\)\].*/\1/p')
echo "deploy: ok"
