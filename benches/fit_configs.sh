# The timed `mipfit fit` configurations shared by fit_bench.sh and compare_builds.sh (sourced).
#
# fit_opts NAME: prints the `mipfit fit` options of configuration NAME, one per line; exits 2
# for an unknown name. Read them with `mapfile -t opts < <(fit_opts NAME)`.
FIT_CONFIGS="blinn-phong ggx ggx-aniso"
fit_opts() {
  case "$1" in
    blinn-phong) ;;
    ggx) printf '%s\n' --brdf ggx ;;
    ggx-aniso) printf '%s\n' --brdf ggx --lobe aniso ;;
    # Not in FIT_CONFIGS: the closed-form chain, whose time is mostly the distant level.
    toksvig) printf '%s\n' --method toksvig ;;
    *) echo "$(basename "$0"): unknown fit configuration '$1' (one of: $FIT_CONFIGS toksvig)" >&2; exit 2 ;;
  esac
}
