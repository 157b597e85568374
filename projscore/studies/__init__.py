"""The paper's studies (section 4), computed from run artifacts only."""
