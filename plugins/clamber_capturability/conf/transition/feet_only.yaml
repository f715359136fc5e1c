# The Fig. 3.1 contact projection with foot transitions only (§7.7: "each action is a foot contact
# transition"); palms are capture options of the capturability cost, not planned contacts.
# Usage: transition=feet_only
defaults:
  - contact_projection
  - _self_
palms: false
