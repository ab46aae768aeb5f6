  // The closure prelude.js opens.
})();
