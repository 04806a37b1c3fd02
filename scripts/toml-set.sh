# Sourced by the scripts that run firefront on an edited copy of a config (bench-step.sh,
# train-seeds.sh): `toml_set FILE SECTION KEY VALUE` replaces KEY in [SECTION] of FILE, or adds it
# after the section's last line (and the header, if the section is missing). VALUE is TOML as
# written (strings keep their quotes: '"native"'). SECTION "" is the top level.
toml_set() {
  local file="$1" sec="[$2]" key="$3" val="$4"
  [ -n "$2" ] || sec=""
  awk -v sec="$sec" -v key="$key" -v val="$val" '
    BEGIN { insec = (sec == "") }
    /^\[/ { if (insec && !done) { print key " = " val; done = 1 } insec = ($0 == sec) }
    insec && $1 == key && !done { print key " = " val; done = 1; next }
    { print }
    END { if (!done) { if (!insec) print sec; print key " = " val } }' "$file" > "$file.new" && mv "$file.new" "$file"
}

# `toml_set_all FILE WHO section.key=value ...`: toml_set for each assignment; WHO names the
# calling script in the error for an argument that is not section.key=value.
toml_set_all() {
  local file="$1" who="$2" s k v; shift 2
  for s in "$@"; do
    k="${s%%=*}"; v="${s#*=}"
    [ "${k#*.}" != "$k" ] && [ "$s" != "$k" ] || { echo "$who: '$s' is not section.key=value" >&2; return 2; }
    toml_set "$file" "${k%%.*}" "${k#*.}" "$v"
  done
}
