"""Contact laws: geometry, one module per slot (normal, damping, tangential), the
tangential springs' lifetime (history) and the model that assembles them."""
