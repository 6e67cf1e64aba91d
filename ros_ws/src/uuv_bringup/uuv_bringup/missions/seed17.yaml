# The default mission, as a file: the generator (docs/design.md §2)'s scenario 17, flown by RA-SAA+FB.
name: seed 17
method: ra-saa-fb
eps: 0.2
scenario:
  seed: 17
