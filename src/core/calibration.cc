// Placeholder: to be written by the module owner.
