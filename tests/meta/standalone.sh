# SPDX-License-Identifier: GPL-3.0-or-later
# The repository stands alone: no file of it (code, configs, tests, docs)
# names a file or an absolute path outside it, and every relative link in
# README.md and docs/**/*.md leads to a file of the repository (and, for a
# .md#anchor, to a heading of that file); every source file the docs name
# exists.  Prints each hit as FILE:LINE.
# Usage: tests/meta/standalone.sh [BUILD_DIR]   (the build is not used)
. tests/lib.sh

# The real checkout, also when run from tests/run.sh's tree of links
# (SANITIZE=1), which has no .git: found from this script's own path.
top=$(cd "$(dirname "$(readlink -f "$0")")/../.." && pwd) || fail "no checkout"
cd "$top" || fail "cannot cd to the checkout"

# Files to search: tracked and new (untracked, not ignored) files in a git
# checkout; otherwise every file but build output and dependencies.
# web/package-lock.json is npm's (its URLs are not ours).
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
	git ls-files -z --cached --others --exclude-standard >"$T/files0"
else
	find . \( -name .git -o -name 'build' -o -name 'build-*' -o -name node_modules \) -prune \
		-o -type f -print0 | sed -z 's|^\./||' >"$T/files0"
fi
tr '\0' '\n' <"$T/files0" | grep -vx 'web/package-lock.json' | while IFS= read -r f; do
	[ -f "$f" ] && printf '%s\0' "$f"
done >"$T/files"
[ -s "$T/files" ] || fail "no files to search in $top"

# The patterns are built from pieces so that this file does not match them:
# the paper's list of errata, the VM notes, and the machine's shared tree.
n=NO; n=${n}TES
w=work
s=shared
bad=0
# the bare word too ("as the notes say"), not only the file's name
for p in "$n.md" "QEMU-$n" "/$w/" "../$s" "-w $n"; do
	case "$p" in
	'-w '*) p=${p#-w } word=-w ;;
	*) word= ;;
	esac
	xargs -0 grep -HnIF $word -e "$p" -- <"$T/files" >"$T/hits"
	if [ -s "$T/hits" ]; then
		echo "references outside the repository ('$p'${word:+, as a word}):"
		sed 's/^/    /' "$T/hits"
		bad=1
	fi
done

# GitHub's anchor of a heading: lower case, punctuation but - and _ dropped,
# spaces to -.  Non-ASCII letters are kept (bytes outside [:punct:] in C).
anchors() {
	LC_ALL=C awk '
		/^```/ { fence = !fence; next }
		fence || !/^#+ / { next }
		{
			h = $0
			sub(/^#+ +/, "", h)
			sub(/ +#* *$/, "", h)
			h = tolower(h)
			out = ""
			for (i = 1; i <= length(h); i++) {
				c = substr(h, i, 1)
				if (c == " ")
					out = out "-"
				else if (c == "-" || c == "_" || c !~ /[[:punct:]]/)
					out = out c
			}
			k = out
			if (seen[out]++)
				k = out "-" (seen[out] - 1)
			print k
		}' "$1"
}

# Every [text](target) outside code: FILE:LINE TARGET, one per line.
tr '\0' '\n' <"$T/files" | grep -E '^(README\.md|docs/.*\.md)$' >"$T/mdfiles"
while IFS= read -r md; do
	LC_ALL=C awk -v f="$md" '
		/^```/ { fence = !fence; next }
		fence { next }
		{
			line = $0
			gsub(/`[^`]*`/, "", line)
			while (match(line, /\]\([^)]*\)/)) {
				print f ":" FNR " " substr(line, RSTART + 2, RLENGTH - 3)
				line = substr(line, RSTART + RLENGTH)
			}
		}' "$md"
done <"$T/mdfiles" >"$T/links"
[ -s "$T/links" ] || fail "no links found in README.md and docs/ (is the parser broken?)"

while read -r where target; do
	target=${target%% *} # drop a "title"
	case "$target" in
	http://* | https://* | mailto:*) continue ;;
	'#'*) file=${where%%:*} frag=${target#\#} ;;
	*'#'*) file=${target%%#*} frag=${target#*#} ;;
	*) file=$target frag= ;;
	esac
	case "$target" in
	'#'*) ;;
	/*)
		echo "$where: absolute link: $target"
		bad=1
		continue
		;;
	*) file=$(dirname "${where%%:*}")/$file ;;
	esac
	if [ ! -e "$file" ]; then
		echo "$where: link to a missing file: $target"
		bad=1
	elif [ -n "$frag" ] && [ "${file%.md}" != "$file" ] && ! anchors "$file" | grep -qxF -- "$frag"; then
		echo "$where: link to a missing heading: $target"
		bad=1
	fi
done <"$T/links"

# Source files the docs name (`room/file.c`, `room/file.h`) exist: a file
# moved without its docs shows here.  Paths under build/ are generated.
grep -HnoE '(^|[^/A-Za-z_.-])(config|model|hal|daemon|analysis|cli|web|tools|tests/[a-z]+)/[A-Za-z0-9_.-]+\.[ch]\b' \
	README.md $(cat "$T/mdfiles") 2>/dev/null | sed -E 's#^([^:]*:[0-9]+:)[^a-z]?#\1 #' >"$T/named"
named=0
while read -r where path; do
	named=$((named + 1))
	[ -e "$path" ] && continue
	echo "${where%:} names a source file that does not exist: $path"
	bad=1
done <"$T/named"

[ "$bad" -eq 0 ] || fail "the repository does not stand alone (see above)"
echo "standalone: $(tr -cd '\0' <"$T/files" | wc -c) files searched, $(wc -l <"$T/links") links and $named source paths checked"
