#!/usr/bin/env bash
# Fails when the prose of docs/, models/ or configs/ places an experiment by an ordinal of when it
# was written ("the fourth session", "at the end of the session", "601–750 in the sixth") instead
# of by what a reader can find: its date, its config and its commit (issue 35). Each line is read
# joined to the next, so a phrase broken by the line wrap is caught too; ordinals of anything else
# ("the first UAV", "a fifth of its score", "the first 50 validation seeds") pass.
#   scripts/check-doc-history.sh            # the tracked .md, .toml and .txt files of those folders
#   scripts/check-doc-history.sh FILE...    # these files
set -euo pipefail
if [ $# -eq 0 ]; then
  cd "$(dirname "${BASH_SOURCE[0]}")/.."
  mapfile -t files < <(git ls-files -- 'docs/*.md' 'docs/*.txt' 'models/*.md' 'models/*.toml' \
    'configs/*.toml')
else
  files=("$@")
fi
exec perl -e '
  my $ord = "first|second|third|fourth|fifth|sixth|seventh|eighth|ninth|tenth|eleventh|twelfth|"
          . "thirteenth|fourteenth|fifteenth|sixteenth|seventeenth|eighteenth|nineteenth|twentieth";
  my $late = $ord =~ s/^first\|second\|//r;
  my $pat = qr{
      \b(?:$ord|this|that|the|same|next|previous|earlier|later|last|one|a|whole|between|across|span|at)
        \s+sessions?\b                                      # "the fourth session", "this session"
    | \bsessions?(?:\x27s?)?\s+(?:ends?|budget)\b         # "at session ends", "the session'"'"'s budget"
    | \b(?:in|from|of|by|since|until|before|after)\s+the\s+(?:$late)(?=\s*(?:[,;:.)]|$))
                                                          # "601–750 in the sixth,"
    | \bfirst\s+run\s+of\b                                # "the first run of"
  }xi;
  my $bad = 0;
  for my $f (@ARGV) {
    open my $h, "<", $f or die "$f: $!\n";
    my @l = <$h>;
    chomp @l;
    for my $i (0 .. $#l) {
      my $both = $l[$i] . " " . ($l[$i + 1] // "");
      # A phrase wholly on the next line is reported there, not here.
      next unless $both =~ $pat && ($l[$i] =~ $pat || ($l[$i + 1] // "") !~ $pat);
      print "$f:", $i + 1, ": $l[$i]\n";
      $bad = 1;
    }
  }
  if ($bad) {
    print STDERR "Ordinal history in the docs: name the experiment by its date, config and commit "
               . "(git log --format=\"%h %ad %s\" --date=short -- FILE), not by when it was written.\n";
  }
  exit $bad;
' "${files[@]}"
