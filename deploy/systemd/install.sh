#!/bin/sh
# Install the croprow-edge daemon as a systemd service (run as root from a source checkout):
#   sudo deploy/systemd/install.sh [--with-realsense]
# Creates a venv under /opt/croprow-edge, installs the package (and pyrealsense2 with
# --with-realsense), installs the unit, the RealSense udev rule and an example config (an
# existing /etc/croprow-edge/croprow-edge.toml is kept), reloads systemd and udev, then runs
# edge-daemon --check on the config (its exit status is the script's when it fails).
# It does not enable or start the service: systemctl enable --now croprow-edge
set -eu

PREFIX=/opt/croprow-edge
VENV="$PREFIX/venv"
CONF_DIR=/etc/croprow-edge
UNIT_DIR=/etc/systemd/system
UDEV_DIR=/etc/udev/rules.d
PYTHON=${PYTHON:-python3}
HERE=$(cd "$(dirname "$0")" && pwd)
SRC=$(cd "$HERE/../.." && pwd)
EXTRAS=""

for arg in "$@"; do
    case "$arg" in
        --with-realsense) EXTRAS="[realsense]" ;;
        -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
        *) echo "install.sh: unknown option $arg" >&2; exit 64 ;;
    esac
done

if [ "$(id -u)" -ne 0 ]; then
    echo "install.sh: run as root (sudo $0)" >&2
    exit 77
fi

echo "== venv $VENV"
install -d -m 0755 "$PREFIX"
"$PYTHON" -m venv "$VENV"
"$VENV/bin/pip" install --upgrade pip
"$VENV/bin/pip" install "$SRC$EXTRAS"
# the service's file system is read-only: compile byte code now
"$VENV/bin/python" -m compileall -q "$VENV/lib" >/dev/null || true
[ -f "$SRC/README.md" ] && install -m 0644 "$SRC/README.md" "$PREFIX/README.md"

echo "== unit $UNIT_DIR/croprow-edge.service"
install -m 0644 "$HERE/croprow-edge.service" "$UNIT_DIR/croprow-edge.service"

echo "== udev rule $UDEV_DIR/99-realsense-libusb.rules"
install -m 0644 "$HERE/99-realsense-libusb.rules" "$UDEV_DIR/99-realsense-libusb.rules"

echo "== config $CONF_DIR/croprow-edge.toml"
install -d -m 0755 "$CONF_DIR"
# secrets (Zenoh password, TLS key) go to a root-only folder and reach the service as
# systemd credentials (LoadCredential= in the unit); the config names no secret itself
install -d -m 0700 "$CONF_DIR/secrets"
install -m 0644 "$SRC/deploy/zenoh/router-acl.json5" "$CONF_DIR/zenoh-router-acl.json5.example"
if [ -e "$CONF_DIR/croprow-edge.toml" ]; then
    echo "   kept the existing config; the example is $CONF_DIR/croprow-edge.toml.example"
    install -m 0640 "$HERE/croprow-edge.toml" "$CONF_DIR/croprow-edge.toml.example"
else
    install -m 0640 "$HERE/croprow-edge.toml" "$CONF_DIR/croprow-edge.toml"
fi

echo "== reloading systemd and udev"
systemctl daemon-reload
udevadm control --reload-rules
udevadm trigger --subsystem-match=usb --subsystem-match=video4linux || true

echo "== edge-daemon --check (the config, the model, the source and the listen ports, as a start would)"
rc=0
"$VENV/bin/edge-daemon" --check --config "$CONF_DIR/croprow-edge.toml" || rc=$?
if [ "$rc" -ne 0 ]; then
    echo "install.sh: installed, but edge-daemon --check exited $rc (the line above says why; exit statuses in" >&2
    echo "install.sh: README.md): edit $CONF_DIR/croprow-edge.toml, run the check again, then enable the service" >&2
    exit "$rc"
fi
echo "done. Start with: systemctl enable --now croprow-edge; logs: journalctl -u croprow-edge -f"
