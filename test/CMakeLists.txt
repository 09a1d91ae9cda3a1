# placeholder until targets land
