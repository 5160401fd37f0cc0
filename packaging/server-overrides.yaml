# What the Debian package's /etc/vemx/server.yaml changes of vemx-server's defaults; the build prints the whole
# configuration with these (`vemx-server --config THIS --print-config`), so the conffile lists every field.
data: /var/lib/vemx
default_models: @VEMX_MODELS_DIR@
