#!/usr/bin/env bash
# Get the shared motion-capture clips the tests read (README "Getting the clips").
#
#   tools/fetch-mocap.sh DIR           download every clip of tools/mocap-sources.tsv that DIR
#                                      lacks (from its origin repository, at the listed commit),
#                                      put the manifests of tools/mocap-manifests/ beside them,
#                                      and verify the sha256 of every clip, old or new
#   tools/fetch-mocap.sh --verify DIR  no network: check that every listed clip is in DIR with
#                                      the listed sha256, that DIR's manifests are the committed
#                                      copies, and that the list agrees with those (python3)
#   tools/fetch-mocap.sh --help
#
# Beside a clone: tools/fetch-mocap.sh ../shared/mocap (the tests' default folder; any other
# folder works with PRIMO_MOCAP_DIR=DIR). Downloads go to a temporary file in the target folder
# and are renamed into place only once their sha256 matches, so DIR never holds a half-written
# or wrong clip under a listed name. A clip in DIR with another sha256 is reported, not
# replaced: delete it to download it again. Exit status: 0 when every clip and manifest checks
# out, 1 otherwise, 2 on a usage error. Progress lines only on a terminal.
# Needs: bash, curl or wget, sha256sum (or shasum), cmp, mktemp.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tsv="$here/mocap-sources.tsv"
committed="$here/mocap-manifests"
me="fetch-mocap.sh"

usage() {
  sed -n '2,19s/^# \{0,1\}//p' "$here/fetch-mocap.sh"
}

mode=fetch
dir=
while [ $# -gt 0 ]; do
  case "$1" in
    -h | --help) usage; exit 0 ;;
    --verify | --check) mode=verify ;;
    --) shift; [ $# -eq 1 ] || { usage >&2; exit 2; }; dir="$1" ;;
    -*) echo "$me: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) [ -z "$dir" ] || { echo "$me: one DIR only (see --help)" >&2; exit 2; }; dir="$1" ;;
  esac
  shift
done
if [ -z "$dir" ]; then
  usage >&2
  exit 2
fi
dir="${dir%/}"
[ -n "$dir" ] || dir=/

if [ -t 1 ]; then progress=1; else progress=0; fi
say() {
  if [ "$progress" = 1 ]; then printf '%s\n' "$*"; fi
}
problem() {
  printf '%s: %s\n' "$me" "$*" >&2
  problems=$((problems + 1))
}
problems=0

if command -v sha256sum >/dev/null 2>&1; then
  sha256_of() { local s; s="$(sha256sum <"$1")"; printf '%s' "${s%% *}"; }
elif command -v shasum >/dev/null 2>&1; then
  sha256_of() { local s; s="$(shasum -a 256 <"$1")"; printf '%s' "${s%% *}"; }
else
  echo "$me: needs sha256sum (coreutils) or shasum" >&2
  exit 1
fi
size_of() { wc -c <"$1" | tr -d ' '; }

# The list: path, sha256, bytes, licence, url (tab-separated; '#' lines are comments).
paths=() sums=() sizes=() licences=() urls=()
[ -f "$tsv" ] || { echo "$me: $tsv is missing" >&2; exit 1; }
while IFS=$'\t' read -r p s b l u extra <&3; do
  case "$p" in '#'* | '') continue ;; esac
  if [ -n "${extra:-}" ] || [ -z "$u" ] ||
    ! [[ "$p" =~ ^[A-Za-z0-9_][A-Za-z0-9._-]*(/[A-Za-z0-9_][A-Za-z0-9._-]*)?$ ]] ||
    ! [[ "$s" =~ ^[0-9a-f]{64}$ ]] || ! [[ "$b" =~ ^[0-9]+$ ]] || ! [[ "$u" =~ ^https:// ]]; then
    echo "$me: $tsv: malformed row for '$p' (regenerate it with tools/mocap-sources.sh)" >&2
    exit 1
  fi
  paths+=("$p") sums+=("$s") sizes+=("$b") licences+=("$l") urls+=("$u")
done 3<"$tsv"
n=${#paths[@]}
[ "$n" -gt 0 ] || { echo "$me: $tsv lists no clips" >&2; exit 1; }

# Committed manifests (manifest.json, styles/manifest.json, ...), relative paths.
manifests=()
while IFS= read -r m; do
  manifests+=("${m#"$committed"/}")
done < <(find "$committed" -name manifest.json -type f | LC_ALL=C sort)
[ "${#manifests[@]}" -gt 0 ] || { echo "$me: no manifests in $committed" >&2; exit 1; }

# Whether DIR/$1 has sha256 $2 ($3 bytes); reports a mismatch. 0: good, 1: missing, 2: wrong.
check_clip() {
  local f="$dir/$1" got
  [ -f "$f" ] || return 1
  got="$(sha256_of "$f")"
  if [ "$got" != "$2" ]; then
    problem "$f: sha256 $got ($(size_of "$f") bytes), expected $2 ($3 bytes); not replaced: delete it to download it again"
    return 2
  fi
  return 0
}

licence_note() {
  local i nc=0
  for ((i = 0; i < n; i++)); do
    case "${licences[i]}" in *CC-BY-NC*) nc=$((nc + 1)) ;; esac
  done
  cat <<EOF
Licences (README "Getting the clips"): the $nc Bandai Namco clips (bandai*.bvh) are CC BY-NC 4.0,
NON-COMMERCIAL use only, attribution "(c) 2022 Bandai Namco Research Inc." (cite arXiv:2306.08861);
the cmu_* clips are under the CMU Graphics Lab Motion Capture Database terms; the rest are MIT or
BSD-3-Clause as their origin repositories say. Do not commit the clips to this repository.
EOF
}

# ---------------------------------------------------------------- verify: no network
if [ "$mode" = verify ]; then
  [ -d "$dir" ] || { echo "$me: $dir is not a directory" >&2; exit 1; }
  missing=0 good=0
  for ((i = 0; i < n; i++)); do
    rc=0
    check_clip "${paths[i]}" "${sums[i]}" "${sizes[i]}" || rc=$?
    case $rc in
      0) good=$((good + 1)); say "ok       ${paths[i]}" ;;
      1) missing=$((missing + 1)); problem "$dir/${paths[i]}: missing (${urls[i]})" ;;
    esac
  done
  for m in "${manifests[@]}"; do
    if [ ! -f "$dir/$m" ]; then
      problem "$dir/$m: missing (tools/fetch-mocap.sh $dir puts the committed copy there)"
    elif ! cmp -s "$committed/$m" "$dir/$m"; then
      problem "$dir/$m differs from tools/mocap-manifests/$m: if the clips changed on purpose, run tools/mocap-sources.sh --from $dir and commit tools/mocap-sources.tsv and tools/mocap-manifests/"
    else
      say "ok       $m"
    fi
  done
  while IFS= read -r m; do
    m="${m#"$dir"/}"
    [ -f "$committed/$m" ] ||
      problem "$dir/$m is not in tools/mocap-manifests/ (a new set? run tools/mocap-sources.sh --from $dir)"
  done < <(find "$dir" -maxdepth 2 -name manifest.json -type f | LC_ALL=C sort)
  if command -v python3 >/dev/null 2>&1; then
    if ! out="$(bash "$here/mocap-sources.sh" --check 2>&1)"; then
      printf '%s\n' "$out" >&2
      problem "tools/mocap-sources.tsv does not agree with tools/mocap-manifests/"
    fi
  elif [ -n "${CI:-}" ] && [ "${CI:-}" != false ] && [ "${CI:-}" != 0 ]; then
    problem "python3 is missing: cannot check tools/mocap-sources.tsv against tools/mocap-manifests/"
  else
    echo "$me: python3 is missing: tools/mocap-sources.tsv not checked against tools/mocap-manifests/" >&2
  fi
  if [ "$problems" -gt 0 ]; then
    echo "$me: $dir: $good of $n clips verified, $missing missing, $((n - good - missing)) with another sha256; $problems problem(s) in all" >&2
    exit 1
  fi
  echo "$dir: all $n clips and ${#manifests[@]} manifests verified (sha256 against tools/mocap-sources.tsv)"
  exit 0
fi

# ---------------------------------------------------------------- fetch
if command -v curl >/dev/null 2>&1; then
  get() { curl -fsSL --retry 3 --connect-timeout 30 -o "$2" "$1"; }
elif command -v wget >/dev/null 2>&1; then
  get() { wget -q --tries=3 --timeout=30 -O "$2" "$1"; }
else
  get() { echo "$me: needs curl or wget to download" >&2; return 1; }
fi

tmp=
cleanup() { if [ -n "$tmp" ]; then rm -f -- "$tmp"; fi; }
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
mode_bits="$(printf '%o' $((0666 & ~0$(umask))))"

# A temporary file beside DIR/$1 (same file system, so the rename is atomic).
new_tmp() {
  local dest="$dir/$1"
  mkdir -p -- "$(dirname -- "$dest")"
  tmp="$(mktemp "$(dirname -- "$dest")/.$(basename -- "$dest").part.XXXXXX")"
}
# Move the temporary file to DIR/$1.
commit_tmp() {
  chmod "$mode_bits" "$tmp"
  mv -f -- "$tmp" "$dir/$1"
  tmp=
}

mkdir -p -- "$dir"
fetched=0 copied=0 good=0 failed_in_row=0
for ((i = 0; i < n; i++)); do
  p="${paths[i]}" s="${sums[i]}" b="${sizes[i]}" u="${urls[i]}"
  rc=0
  check_clip "$p" "$s" "$b" || rc=$?
  if [ $rc -eq 0 ]; then
    good=$((good + 1)); say "ok       $p"; continue
  elif [ $rc -eq 2 ]; then
    continue
  fi
  new_tmp "$p"
  # The same clip under another name already here (the styles/ copies of the top folder's
  # Bandai walk and run): copy it rather than download it again.
  src=
  for ((j = 0; j < n; j++)); do
    if [ "$j" != "$i" ] && [ "${sums[j]}" = "$s" ] && [ -f "$dir/${paths[j]}" ] &&
      [ "$(sha256_of "$dir/${paths[j]}")" = "$s" ]; then
      src="$dir/${paths[j]}"; break
    fi
  done
  if [ -n "$src" ]; then
    cp -- "$src" "$tmp"
    how="copied from ${src#"$dir"/}"
  elif [ "$failed_in_row" -ge 3 ]; then
    rm -f -- "$tmp"; tmp=
    problem "$dir/$p: not downloaded (three downloads in a row failed): $u"
    continue
  else
    say "get      $p ($b bytes) from $u"
    if ! get "$u" "$tmp"; then
      rm -f -- "$tmp"; tmp=
      failed_in_row=$((failed_in_row + 1))
      problem "$dir/$p: download failed: $u"
      continue
    fi
    failed_in_row=0
    how="downloaded"
  fi
  got="$(sha256_of "$tmp")"
  if [ "$got" != "$s" ]; then
    problem "$dir/$p: the download has sha256 $got ($(size_of "$tmp") bytes), expected $s ($b bytes): not kept ($u)"
    rm -f -- "$tmp"; tmp=
    continue
  fi
  commit_tmp "$p"
  good=$((good + 1))
  if [ -n "$src" ]; then copied=$((copied + 1)); else fetched=$((fetched + 1)); fi
  say "ok       $p ($how)"
done

# The manifests last, and only into a complete folder: the tests read DIR only when its
# manifest.json is there, so an incomplete download makes them skip, not fail.
clip_problems=$problems
for m in "${manifests[@]}"; do
  if [ ! -f "$dir/$m" ] && [ "$clip_problems" -gt 0 ]; then
    problem "$dir/$m: not written while clips are missing or wrong (run this again)"
  elif [ ! -f "$dir/$m" ]; then
    new_tmp "$m"
    cp -- "$committed/$m" "$tmp"
    commit_tmp "$m"
    say "ok       $m (from tools/mocap-manifests/)"
  elif ! cmp -s "$committed/$m" "$dir/$m"; then
    problem "$dir/$m differs from tools/mocap-manifests/$m: not replaced (delete it to take the committed copy)"
  else
    say "ok       $m"
  fi
done

licence_note
if [ "$problems" -gt 0 ]; then
  echo "$me: $dir: $good of $n clips verified ($fetched downloaded, $copied copied); $problems problem(s)" >&2
  exit 1
fi
echo "$dir: all $n clips verified ($fetched downloaded, $copied copied locally) and ${#manifests[@]} manifests in place"
